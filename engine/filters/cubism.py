"""Cubism (after GEGL ``cubism``: tile size 10, tile saturation 2.5).

One square tile per ``tile``-sized grid cell, centred at a random point of the cell, rotated by a
random angle, ``saturation`` times the cell size, flat in the colour under its centre, laid in a
random order. Drawn without a loop over tiles: each tile gets a unique priority; per angle bin
(12 over 90°, a square repeats every 90°) the priorities at the tile centres are dilated by a
line along the bin's direction and then by the perpendicular line, which sweeps the rotated
square; the maximum over the bins is the tile on top at every pixel.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from ..marks.common import gaussian, planes
from .registry import register

ANGLE_BINS = 12

#: Longest line drawn as one kernel; longer ones are a short line swept along a comb of its copies.
SHORT_LINE = 24


def _line_kernel(length: int, step: int, theta: float) -> np.ndarray:
    """uint8 kernel: 4-connected line of ``length`` px at ``theta`` (y up), sampled every ``step`` px."""
    size = length | 1
    kernel = np.zeros((size, size), np.uint8)
    centre = size // 2
    direction = np.array([np.cos(theta), -np.sin(theta)])
    if step == 1:
        a, b = (np.round(centre + s * direction * (length - 1) / 2).astype(int) for s in (-1, 1))
        cv2.line(kernel, tuple(a), tuple(b), 1, 1, lineType=4)
        return kernel
    for t in np.arange(-(length - 1) / 2, (length - 1) / 2 + step, step):
        x, y = np.round(centre + np.clip(t, -(length - 1) / 2, (length - 1) / 2) * direction).astype(int)
        kernel[y, x] = 1
    return kernel


def dilate_line(plane: np.ndarray, length: int, theta: float) -> np.ndarray:
    """Grey dilation by a centred line of ``length`` px at angle ``theta``; cost ~ 2·sqrt(length) for long lines."""
    if length <= SHORT_LINE:
        return cv2.dilate(plane, _line_kernel(length, 1, theta))
    piece = int(np.ceil(np.sqrt(length)))
    short = cv2.dilate(plane, _line_kernel(piece + 1, 1, theta))  # +1: neighbouring pieces overlap
    return cv2.dilate(short, _line_kernel(length - piece, piece, theta))


def top_tiles(shape: tuple[int, int], ys: np.ndarray, xs: np.ndarray, angles: np.ndarray, side: int, rng) -> np.ndarray:
    """Int H×W: index of the tile on top at each pixel, −1 where no tile reaches."""
    # Unique priorities; uint16 dilates about twice as fast as float32 (exact below 2**24).
    dtype = np.uint16 if ys.size < 2**16 - 1 else np.float32
    priority = (rng.permutation(ys.size) + 1).astype(dtype)
    bins = np.minimum((angles / (np.pi / 2) * ANGLE_BINS).astype(np.int64), ANGLE_BINS - 1)
    top = np.zeros(shape, dtype)
    for b in range(ANGLE_BINS):
        chosen = bins == b
        if not chosen.any():
            continue
        seeds = np.zeros(shape, dtype)
        seeds[ys[chosen], xs[chosen]] = priority[chosen]
        theta = (b + 0.5) * (np.pi / 2) / ANGLE_BINS
        swept = dilate_line(dilate_line(seeds, side, theta), side, theta + np.pi / 2)
        np.maximum(top, swept, out=top)
    tile_of_priority = np.full(ys.size + 1, -1, np.int64)
    tile_of_priority[priority.astype(np.int64)] = np.arange(ys.size)
    return tile_of_priority[top.astype(np.int64)]


@register(
    "cubism",
    label="Cubism",
    help="The photo rebuilt from overlapping flat square tiles at random angles.",
    params=[
        Param("tile", "float", 10.0, "spacing of the tiles", min=2.0, max=256.0, length=True, mark=True),
        Param("saturation", "float", 2.5, "tile side as a multiple of the spacing", min=1.0, max=10.0),
        seed_param("random seed of the tile layout, angles and order"),
    ],
)
def cubism(rgb: np.ndarray, *, tile: float, saturation: float, seed: int) -> np.ndarray:
    """The photo rebuilt from rotated flat square tiles in random order, each the (lightly blurred) colour under its centre."""
    rng = np.random.default_rng(seed)
    h, w = rgb.shape[:2]
    side = max(2, int(round(tile * saturation)))
    margin = side  # tiles centred off the image still cover its border
    rows, cols = int(np.ceil((h + 2 * margin) / tile)), int(np.ceil((w + 2 * margin) / tile))
    ys = np.minimum(((np.arange(rows)[:, None] + rng.random((rows, cols))) * tile).astype(np.int64), h + 2 * margin - 1).ravel()
    xs = np.minimum(((np.arange(cols)[None, :] + rng.random((rows, cols))) * tile).astype(np.int64), w + 2 * margin - 1).ravel()
    angles = rng.random(ys.size) * (np.pi / 2)
    top = top_tiles((h + 2 * margin, w + 2 * margin), ys, xs, angles, side, rng)[margin:-margin, margin:-margin]
    # Tiles with saturation near 1 can leave gaps: those pixels take the tile of their own grid cell.
    gaps = top < 0
    if gaps.any():
        gy, gx = np.nonzero(gaps)
        top[gaps] = ((gy + margin) // tile).astype(np.int64) * cols + ((gx + margin) // tile).astype(np.int64)
    cy, cx = np.clip(ys - margin, 0, h - 1), np.clip(xs - margin, 0, w - 1)
    colours = [p[cy, cx] for p in planes(gaussian(rgb, tile / 4))]
    return np.dstack([c[top] for c in colours])
