"""Stage 5, gradient-domain fusion (Pérez et al. 2003), one stage at a time — and all at once.

Inside the mask Ω the result f has the gradients of ``src`` and meets ``base`` on Ω's boundary;
outside Ω it is ``base``. Written as the correction ``d = f − src``: Δd = 0 in Ω with
d = base − src on the pixels next to Ω, Neumann at the image border (see :mod:`..poisson`). Every
4-connected piece of Ω touches a pixel outside it — unless Ω is the whole image (a piece closed
under adjacency is the whole grid): then there is no boundary value, and the correction is the
constant that keeps the mean of ``base``.

The solve fuses colour, but a medium's marks (hatching, brush strokes, paper grain) would still
start and stop dead on the seam. With a ``texture_fade`` the guidance is cross-faded instead: over
the first ``texture_fade`` px inside Ω the fine texture of ``base`` runs on and fades out while
that of ``src`` fades in (see :func:`faded_source`); the colour is still left to the solve.

:func:`fuse_all` is a different model, a single solve for all regions, labelled as such.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .. import poisson
from ..runtime import tiles
from .fade import faded_source
from ..errors import MixmediaError
from ..params import Param, scale_lengths

#: How a stage is solved: "exact" (multigrid, within 0.5/255 of the direct solve), "fast"
#: (a preview: one nested iteration, RMS error at most 1/255 — 0.2–0.3/255 on clustering masks,
#: max a few levels at narrow necks — pixels outside the mask untouched), "direct" (SuperLU, the
#: reference, far slower than the multigrid).
FUSE_METHOD = Param(
    "method",
    "choice",
    "exact",
    "Poisson solver: exact (multigrid), fast (approximate preview) or direct (sparse LU reference, slow)",
    choices=("exact", "fast", "direct"),
)

TEXTURE_FADE = Param(
    "texture_fade",
    "float",
    12.0,
    "Width of the band inside the region over which the source's marks fade in and the base's fade out "
    "(0: the marks stop dead at the seam)",
    min=0.0,
    max=200.0,
    length=True,
)


def _check(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> None:
    if base.shape != src.shape or base.ndim != 3:
        raise MixmediaError(f"fuse: base {base.shape} and source {src.shape} must be the same H×W×C")
    if mask.shape != base.shape[:2] or mask.dtype != bool:
        raise MixmediaError(f"fuse: mask must be bool {base.shape[:2]}, got {mask.dtype} {mask.shape}")


def _solver(method: str):
    if method == "exact":
        return poisson.membrane_multigrid
    if method == "fast":
        return poisson.membrane_preview
    if method == "direct":
        return poisson.membrane_direct
    raise MixmediaError(f"fuse: method must be one of {', '.join(FUSE_METHOD.choices)}, got {method!r}")


def fuse(
    base: np.ndarray, src: np.ndarray, mask: np.ndarray, method: str = "exact", texture_fade: float | None = None,
    distance: np.ndarray | None = None,
) -> np.ndarray:
    """Fuse ``src`` into ``base`` over ``mask``: ``src``'s gradients inside, ``base`` outside and on the seam.

    Parameters
    ----------
    base, src : float32 H×W×C
    mask : bool H×W, the region Ω that takes ``src``'s gradients (any shape: many pieces, holes,
        1-px slivers, touching the frame, empty or the whole image)
    method : "exact" (default; max error below 0.5/255 against "direct"), "fast" (preview, RMS
        error ≤ 1/255) or "direct" (SuperLU; the reference)
    texture_fade : px of this image; the width of the band inside ``mask`` over which the marks
        of ``base`` give way to those of ``src`` (0: ``src``'s gradients right up to the seam, the
        paper's model); None: :data:`TEXTURE_FADE`'s default scaled to this image, as a Poisson
        Fuse node does
    distance : ``blend.seam_distance(mask)``, if already at hand

    Returns
    -------
    float32 H×W×C, bit-for-bit equal to ``base`` outside ``mask``.
    """
    _check(base, src, mask)
    solve = _solver(method)
    if texture_fade is None:
        texture_fade = scale_lengths((TEXTURE_FADE,), {TEXTURE_FADE.name: TEXTURE_FADE.default}, base.shape)[TEXTURE_FADE.name]
    faded = texture_fade > 0 and mask.any() and not mask.all()
    if faded:  # a source given up by its owner (tiles.spare) takes its faded self in place: no image-size copy
        src = faded_source(base, src, mask, texture_fade, distance, out=src if tiles.is_spare(src) else None)
    if mask.all():
        return src.astype(np.float32) + (base - src).mean(axis=(0, 1), dtype=np.float64).astype(np.float32)
    if not mask.any():
        return base.astype(np.float32, copy=True)
    rows, cols = _bounding_box(mask)
    crop = mask[rows, cols]
    if method != "direct" and _in_place_ok(base, src):
        out = base if tiles.is_spare(base) else base.copy()  # the fused image is relaxed where it ends, over the base
        poisson.fuse_in_place(out, src, crop, (rows.start, cols.start), preview=method == "fast")
        return out
    out = base.astype(np.float32, copy=True)
    s = src[rows, cols].astype(np.float32)
    d = solve(base[rows, cols].astype(np.float32) - s, crop)
    np.add(s, d.reshape(s.shape), out=out[rows, cols], where=crop[..., None])
    return out


def _in_place_ok(base: np.ndarray, src: np.ndarray) -> bool:
    """The compiled multigrid reads three-channel C-contiguous float32 images in place."""
    return all(
        image.dtype == np.float32 and image.shape[2] == 3 and image.flags.c_contiguous for image in (base, src)
    )


def _bounding_box(omega: np.ndarray) -> tuple[slice, slice]:
    """Ω's bounding box grown by the 1-px ring of boundary values (clipped to the frame).

    Cutting there changes nothing: every edge of the box that is not the frame holds only
    pixels outside Ω, so the Neumann treatment of the box edge never reaches an unknown.
    """
    ys = np.flatnonzero(omega.any(axis=1))
    xs = np.flatnonzero(omega.any(axis=0))
    h, w = omega.shape
    return slice(max(ys[0] - 1, 0), min(ys[-1] + 2, h)), slice(max(xs[0] - 1, 0), min(xs[-1] + 2, w))


def fuse_all(filtered_list: Sequence[np.ndarray], levels: np.ndarray) -> np.ndarray:
    """All regions in one solve — a different model from the staged :func:`fuse`.

    The guidance field is composite: across a pixel edge inside region k it is the gradient of
    ``filtered_list[k]``; across an edge between two regions it is the mean of both images'
    gradients there. One Neumann Poisson solve over the whole image (a DCT) integrates it, and
    the result gets the mean of the hard composite. Unlike the staged fusion, every pixel may
    move, including those of the base region: colours drift by a smooth, low-frequency amount.

    Parameters
    ----------
    filtered_list : n float32 H×W×C images, one per level
    levels : uint8 H×W, the level (index into ``filtered_list``) that owns each pixel

    Returns
    -------
    float32 H×W×C
    """
    if not filtered_list or levels.ndim != 2 or levels.dtype != np.uint8:
        raise MixmediaError("fuse all: needs at least one filtered image and a uint8 H×W level map")
    shape = filtered_list[0].shape
    if any(f.shape != shape for f in filtered_list) or shape[:2] != levels.shape or len(shape) != 3:
        raise MixmediaError(f"fuse all: filtered images and level map {levels.shape} must share one H×W×C size")
    if int(levels.max()) >= len(filtered_list):
        raise MixmediaError(f"fuse all: level {int(levels.max())} has no filtered image (only {len(filtered_list)})")
    gx = np.zeros((shape[0], shape[1] - 1, shape[2]), np.float32)
    gy = np.zeros((shape[0] - 1, shape[1], shape[2]), np.float32)
    hard = np.zeros(shape, np.float32)
    for k, image in enumerate(filtered_list):
        own = levels == k
        hard[own] = image[own]
        share_x = (0.5 * (own[:, 1:].astype(np.float32) + own[:, :-1]))[..., None]
        share_y = (0.5 * (own[1:].astype(np.float32) + own[:-1]))[..., None]
        gx += share_x * np.diff(image, axis=1)
        gy += share_y * np.diff(image, axis=0)
    return _integrate_neumann(gx, gy, hard.mean(axis=(0, 1)))


def _integrate_neumann(gx: np.ndarray, gy: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """The least-squares f with ∇f ≈ (gx, gy) and the given per-channel mean (DCT-II solve)."""
    import scipy.fft

    h, w = gy.shape[0] + 1, gx.shape[1] + 1
    div = np.zeros((h, w, gx.shape[2]), np.float32)
    div[:, :-1] += gx
    div[:, 1:] -= gx
    div[:-1] += gy
    div[1:] -= gy
    # Δf = div g, with the flux across the frame zero; the DCT-II diagonalises that Laplacian.
    spectrum = scipy.fft.dctn(div, type=2, axes=(0, 1), norm="ortho", workers=2)
    eig = (2 * np.cos(np.pi * np.arange(h) / h) - 2)[:, None] + (2 * np.cos(np.pi * np.arange(w) / w) - 2)[None, :]
    eig[0, 0] = 1.0
    spectrum /= eig[..., None].astype(np.float32)
    spectrum[0, 0] = 0.0
    f = scipy.fft.idctn(spectrum, type=2, axes=(0, 1), norm="ortho", workers=2)
    return (f + mean.astype(np.float32)).astype(np.float32)
