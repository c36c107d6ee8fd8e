"""A sequence's detail levels kept steady: the mixture's thresholds fitted once and smoothed over time, a pixel's level
kept along the flow unless its detail clearly crossed a threshold, and the last render carried forward."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import MixmediaError
from ..segment.cluster import SAMPLE_SIZE, thresholds
from ..segment.mixture import fit_mixture
from .motion import warp


def level_breaks(detail: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """The n − 1 detail values where the levels of a 1-D Gaussian mixture fitted to ``detail`` change, low to high.

    The mixture is :func:`..segment.cluster.cluster`'s (the same subsample and EM). Its argmax need not rise with the
    detail (a broad component also wins a far tail), so the breaks are made monotone: break k is the
    sample quantile that leaves below it the share of the sample the mixture puts below level k. Where
    the argmax does rise within the data, these are its own breaks.
    """
    values = detail.ravel()
    rng = np.random.default_rng(seed)
    sample = values if values.size <= SAMPLE_SIZE else values[rng.integers(0, values.size, SAMPLE_SIZE)]
    if np.unique(sample).size < n:
        raise MixmediaError(f"cluster: the frame has too few distinct detail values to split into {n} levels")
    mixture = fit_mixture(sample.reshape(-1, 1), n, reg_covar=1e-9, seed=seed)
    means = mixture.means.ravel()
    breaks, owners = thresholds(means, mixture.covariances.ravel(), mixture.weights)
    rank = np.empty(n, int)
    rank[np.argsort(means)] = np.arange(n)
    levels = rank[owners][np.searchsorted(breaks, sample, side="right")]
    return np.quantile(sample, [np.mean(levels < k) for k in range(1, n)]).astype(np.float64)


def smoothed_breaks(previous: np.ndarray | None, current: np.ndarray, memory: float) -> np.ndarray:
    """Thresholds carried over time: ``memory`` of the previous frame's and 1 − ``memory`` of this frame's fit."""
    if previous is None:
        return current
    return memory * previous + (1 - memory) * current


def assign_levels(detail: np.ndarray, breaks: np.ndarray, previous: np.ndarray | None = None,
                  keep: np.ndarray | None = None, margin: float = 0.0) -> np.ndarray:
    """uint8 H×W levels of ``detail`` by ``breaks``; with hysteresis where ``keep`` is set.

    Where ``keep`` (the flow is trusted) a pixel keeps its ``previous`` level (the last frame's, warped
    along the flow) unless its detail has crossed a break by more than ``margin`` × that break: a
    pixel does not change level without a reason.
    """
    labels = breaks_passed(breaks, detail)
    if previous is None or keep is None or margin <= 0:
        return labels
    finite = np.where(np.isfinite(breaks), breaks, np.finfo(np.float32).max)
    held = np.maximum(previous, breaks_passed(finite * (1 + margin), detail))
    np.minimum(held, breaks_passed(finite * (1 - margin), detail), out=held)
    return np.where(keep, held, labels)


def breaks_passed(breaks: np.ndarray, values: np.ndarray) -> np.ndarray:
    """uint8: how many of the ascending ``breaks`` (a few) each value is at or above, as
    ``np.searchsorted(breaks, values, side="right")`` — one comparison per break. For float32 values each
    break is first raised to the least float32 not below it, so the float32 comparison decides as the exact one.
    """
    counts = np.zeros(values.shape, np.uint8)
    for edge in np.asarray(breaks, np.float64):
        if values.dtype == np.float32 and np.isfinite(edge):
            edge32 = np.float32(edge)
            edge = np.nextafter(edge32, np.float32(np.inf)) if edge32 < edge else edge32
        counts += values >= edge
    return counts


def carry_forward(previous: np.ndarray, current: np.ndarray, back_flow: np.ndarray, keep: np.ndarray,
                  memory: float, texture_scale: float = 3.0, shared_marks: bool = False) -> np.ndarray:
    """This frame's render with the last one carried along the flow where it is trusted.

    ``back_flow`` runs from this frame to the last (so :func:`.motion.warp` lines the last up with this one);
    where ``keep``, the result is ``memory`` × the warped last render + (1 − ``memory``) × ``current``,
    elsewhere (occluded, new to the frame) it is ``current`` alone; the blend weight is softened over a
    few pixels so no seam shows where the flow stops being trusted.

    A plain blend of two unrelated textures (strokes drawn anew each frame) has less contrast than
    either, and blended frame after frame the strokes fade to a wash. So only the base (a Gaussian of
    ``texture_scale`` px) is blended plainly; the detail above it is blended (in two bands, finer and
    coarser than half that scale), then each band scaled back up to the local contrast of this frame's
    own detail in that band (at most by 1/√(w² + (1 − w)²), what two unrelated textures lose; as in
    Neyret's and Bénard et al.'s contrast-preserving texture blending). Detail the
    two frames share (the photo's edges) loses nothing in the blend, so it is not amplified. With
    ``shared_marks`` (the layers were attached to the scene, so both frames hold the same marks) the
    blend is plain.
    """
    weight = (cv2.GaussianBlur(keep.astype(np.float32), (0, 0), 2.0) * memory)[..., None]
    carried = warp(previous, back_flow, "cubic")
    if shared_marks:
        carried -= current
        carried *= weight
        carried += current
        np.maximum(carried, 0, out=carried)
        return np.minimum(carried, 1, out=carried)
    base = lambda image: cv2.GaussianBlur(image, (0, 0), texture_scale)
    contrast = lambda image: np.sqrt(base((image ** 2).sum(axis=2)) + 1e-8)[..., None]
    most = 1 / np.sqrt(weight ** 2 + (1 - weight) ** 2)
    blended = weight * base(carried) + (1 - weight) * base(current)
    for carried_band, own in zip(_detail_bands(carried, texture_scale), _detail_bands(current, texture_scale)):
        detail = weight * carried_band + (1 - weight) * own
        blended += np.clip(contrast(own) / contrast(detail), 1.0, most) * detail
    return np.clip(blended, 0, 1).astype(np.float32)


def _detail_bands(image: np.ndarray, texture_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The detail of ``image`` above a Gaussian of ``texture_scale`` px, in two bands split at half that scale: the
    finest marks (a pencil's grain) lose more in a blend than the strokes around them, so each keeps its own contrast."""
    finer = cv2.GaussianBlur(image, (0, 0), texture_scale / 2)
    return image - finer, finer - cv2.GaussianBlur(image, (0, 0), texture_scale)
