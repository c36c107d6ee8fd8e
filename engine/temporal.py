"""Temporal coherence for sequences: optical flow, the warping error, and carrying a render forward in time.

Flow is OpenCV's DIS optical flow on the grey input frames. ``flow[y, x]`` moves pixel (x, y) of the
first frame to where it is in the second, so :func:`warp` of the *second* frame by that flow lines
it up with the first. A pixel's flow is trusted when the forward and backward flows cancel (Ruder,
Dosovitskiy and Brox, "Artistic style transfer for videos", 2016); the rest is occluded or
disoccluded. The measure is Lai et al.'s warping error ("Learning blind video temporal
consistency", ECCV 2018), on values in [0, 1].
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from .cluster import SAMPLE_SIZE, thresholds
from .errors import MixmediaError
from .mixture import fit_mixture


def grey8(rgb: np.ndarray) -> np.ndarray:
    """uint8 H×W luma of a float RGB image in [0, 1] (what DIS flow takes)."""
    grey = rgb @ np.array([0.299, 0.587, 0.114], np.float32) if rgb.ndim == 3 else rgb
    return np.clip(grey * 255 + 0.5, 0, 255).astype(np.uint8)


def optical_flow(first: np.ndarray, second: np.ndarray, max_side: int | None = None) -> np.ndarray:
    """float32 H×W×2 DIS flow (medium preset) from ``first`` to ``second`` (float RGB images of one size).

    ``max_side`` computes it on copies whose long side is at most that (a quarter of the pixels of a
    1 MP frame at 800) and scales it back up: the flow of a render carried forward need not be finer.
    """
    if first.shape[:2] != second.shape[:2]:
        raise MixmediaError(f"optical flow: frames of different sizes ({first.shape[1]}×{first.shape[0]} and "
                            f"{second.shape[1]}×{second.shape[0]})")
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    a, b = grey8(first), grey8(second)
    h, w = a.shape
    scale = min(1.0, max_side / max(h, w)) if max_side else 1.0
    if scale == 1.0:
        return dis.calc(a, b, None)
    small = (max(1, round(w * scale)), max(1, round(h * scale)))
    flow = dis.calc(cv2.resize(a, small, interpolation=cv2.INTER_AREA), cv2.resize(b, small, interpolation=cv2.INTER_AREA), None)
    flow = cv2.resize(flow, (w, h), interpolation=cv2.INTER_LINEAR)
    flow[..., 0] *= w / small[0]
    flow[..., 1] *= h / small[1]
    return flow


def warp(image: np.ndarray, flow: np.ndarray, nearest: bool = False) -> np.ndarray:
    """``image`` sampled at x + flow(x): the second frame of a flow lined up with the first.

    ``nearest`` samples without interpolation (for level maps). Pixels that land outside repeat the border.
    """
    h, w = flow.shape[:2]
    grid_x, grid_y = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    interpolation = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    return cv2.remap(image, grid_x + flow[..., 0], grid_y + flow[..., 1], interpolation, borderMode=cv2.BORDER_REPLICATE)


def trusted(forward: np.ndarray, backward: np.ndarray) -> np.ndarray:
    """bool H×W: where ``forward`` (first → second) is confirmed by ``backward`` (second → first).

    Ruder et al.'s test: |w + ŵ|² ≤ 0.01 (|w|² + |ŵ|²) + 0.5, with ŵ the backward flow at x + w(x);
    pixels whose flow leaves the frame are not trusted either.
    """
    returned = warp(backward, forward)
    error = ((forward + returned) ** 2).sum(axis=2)
    bound = 0.01 * ((forward ** 2).sum(axis=2) + (returned ** 2).sum(axis=2)) + 0.5
    h, w = forward.shape[:2]
    grid_x, grid_y = np.meshgrid(np.arange(w), np.arange(h))
    inside = ((grid_x + forward[..., 0] >= 0) & (grid_x + forward[..., 0] <= w - 1)
              & (grid_y + forward[..., 1] >= 0) & (grid_y + forward[..., 1] <= h - 1))
    return (error <= bound) & inside


def warping_error(outputs: Sequence[np.ndarray], inputs: Sequence[np.ndarray]) -> float:
    """Lai et al.'s E_warp: the mean over frame pairs of Σ M (warp(O_t) − O_{t−1})² / Σ M.

    The flow and the mask M (trusted pixels, :func:`trusted`) come from the *input* frames, so the
    outputs are judged by how the scene moved; the inputs' own E_warp is the floor.
    """
    if len(outputs) != len(inputs) or len(inputs) < 2:
        raise MixmediaError(f"warping error: needs as many outputs as inputs, at least 2 (got {len(outputs)} and {len(inputs)})")
    errors = []
    for t in range(1, len(inputs)):
        forward = optical_flow(inputs[t - 1], inputs[t])
        mask = trusted(forward, optical_flow(inputs[t], inputs[t - 1]))
        if not mask.any():
            continue
        difference = ((warp(outputs[t], forward) - outputs[t - 1]) ** 2).sum(axis=2) if outputs[t].ndim == 3 else \
            (warp(outputs[t], forward) - outputs[t - 1]) ** 2
        errors.append(float(difference[mask].sum() / mask.sum()))
    if not errors:
        raise MixmediaError("warping error: no pixel of any frame pair has a trusted flow")
    return float(np.mean(errors))


def level_breaks(detail: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """The n − 1 detail values where the levels of a 1-D Gaussian mixture fitted to ``detail`` change, low to high.

    The mixture is :func:`engine.cluster`'s (the same subsample and EM). Its argmax need not rise with the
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
    labels = np.searchsorted(breaks, detail, side="right").astype(np.uint8)
    if previous is None or keep is None or margin <= 0:
        return labels
    finite = np.where(np.isfinite(breaks), breaks, np.finfo(np.float32).max)
    lowest = np.searchsorted(finite * (1 + margin), detail, side="right")
    highest = np.searchsorted(finite * (1 - margin), detail, side="right")
    held = np.clip(previous.astype(int), lowest, highest).astype(np.uint8)
    return np.where(keep, held, labels)


def carry_forward(previous: np.ndarray, current: np.ndarray, back_flow: np.ndarray, keep: np.ndarray,
                  memory: float, texture_scale: float = 3.0) -> np.ndarray:
    """This frame's render with the last one carried along the flow where it is trusted.

    ``back_flow`` runs from this frame to the last (so :func:`warp` lines the last up with this one);
    where ``keep``, the result is ``memory`` × the warped last render + (1 − ``memory``) × ``current``,
    elsewhere (occluded, new to the frame) it is ``current`` alone; the blend weight is softened over a
    few pixels so no seam shows where the flow stops being trusted.

    A plain blend of two unrelated textures (strokes drawn anew each frame) has less contrast than
    either, and blended frame after frame the strokes fade to a wash. So only the base (a Gaussian of
    ``texture_scale`` px) is blended plainly; the detail above it is blended, then scaled back up to
    the local contrast of this frame's own detail (at most by 1/√(w² + (1 − w)²), what two unrelated
    textures lose; as in Neyret's and Bénard et al.'s contrast-preserving texture blending). Detail the
    two frames share (the photo's edges) loses nothing in the blend, so it is not amplified.
    """
    weight = (cv2.GaussianBlur(keep.astype(np.float32), (0, 0), 2.0) * memory)[..., None]
    carried = warp(previous, back_flow)
    base = lambda image: cv2.GaussianBlur(image, (0, 0), texture_scale)
    carried_base, current_base = base(carried), base(current)
    own = current - current_base
    detail = weight * (carried - carried_base) + (1 - weight) * own
    contrast = lambda image: np.sqrt(base((image ** 2).sum(axis=2)) + 1e-8)[..., None]
    gain = np.clip(contrast(own) / contrast(detail), 1.0, 1 / np.sqrt(weight ** 2 + (1 - weight) ** 2))
    return np.clip(weight * carried_base + (1 - weight) * current_base + gain * detail, 0, 1).astype(np.float32)


def camera_move(photo: np.ndarray, frames: int, size: tuple[int, int], pan: tuple[float, float] = (3.5, 1.5),
                zoom: float = 0.005) -> list[np.ndarray]:
    """A synthetic camera move over a still: ``frames`` views of ``size`` (w, h) panning by ``pan`` px and zooming
    in by ``zoom`` per frame from the top-left of ``photo`` (bilinear; sub-pixel steps), for tests and benchmarks."""
    width, height = size
    views = []
    for t in range(frames):
        scale = 1 + zoom * t
        matrix = np.array([[scale, 0, -pan[0] * t * scale], [0, scale, -pan[1] * t * scale]], np.float32)
        view = cv2.warpAffine(photo, matrix, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        views.append(np.clip(view, 0, 1).astype(np.float32))
    return views
