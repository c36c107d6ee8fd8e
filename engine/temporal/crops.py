"""Painting only where a frame is new: runs of squares around the new pixels, painted with a margin that is thrown
away, so a filter's marks at a crop's edge match the whole frame's."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..params import length_scale


#: Side of the squares, in pixels, in which the pixels a layer paints anew are gathered (one crop painted per run of
#: squares: a filter's own cost per call is a few milliseconds).
REPAINT_TILE = 64


#: Margin, in pixels of a 1-MP frame (scaled up with a larger frame, as a filter's lengths are), painted around each
#: run of squares and thrown away: what a filter does at the edge of a crop (a blur's border, a stroke cut short)
#: stays out of the pixels kept.
REPAINT_HALO = 16


#: Share of the frame past which the crops would cost about what one whole painting does.
WHOLE_FRAME_SHARE = 0.7


#: Pixels kept from a crop's painting around its squares: what bicubic sampling next to a new pixel reads (the crop an
#: anchor keeps of its paintings has a margin of 3).
KEPT_RING = 4


def repaint_boxes(new: np.ndarray, tile: int = REPAINT_TILE) -> list[tuple[int, int, int, int]]:
    """(y0, y1, x0, x1) boxes that cover the True pixels of ``new`` (H×W bool): the ``tile`` px squares holding one,
    taken as runs along each row of squares, a run going on down while the next row has the same run (the strip a pan
    uncovers on a side is one box)."""
    h, w = new.shape
    rows, cols = -(-h // tile), -(-w // tile)
    padded = np.zeros((rows * tile, cols * tile), bool)
    padded[:h, :w] = new
    squares = padded.reshape(rows, tile, cols, tile).any(axis=(1, 3))
    boxes, open_runs = [], {}
    for row in range(rows + 1):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], squares[row], [0]]).astype(np.int8))) if row < rows else []
        runs = list(zip(edges[::2], edges[1::2]))
        for run, first in open_runs.items():
            if run not in runs:
                boxes.append((first * tile, min(row * tile, h), run[0] * tile, min(run[1] * tile, w)))
        open_runs = {run: open_runs.get(run, row) for run in runs}
    return boxes


def painted_around(source: np.ndarray, new: np.ndarray, paint: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``paint``'s painting of ``source`` where ``new`` (H×W bool) is set and :data:`KEPT_RING` px around, zero far from
    it: each of :func:`repaint_boxes` painted on its crop of ``source`` with :data:`REPAINT_HALO` around it. Past
    :data:`WHOLE_FRAME_SHARE` of the frame in crops, or with every pixel new, the whole frame is painted at once."""
    halo = max(REPAINT_HALO, round(REPAINT_HALO * length_scale(new.shape)))
    boxes = [] if new.all() else repaint_boxes(new)
    crops = [grown(box, halo, new.shape) for box in boxes]
    if not boxes or sum((y1 - y0) * (x1 - x0) for y0, y1, x0, x1 in crops) > WHOLE_FRAME_SHARE * new.size:
        return paint(source) if new.any() else np.zeros_like(source)
    fresh = np.zeros_like(source)
    for box, (y0, y1, x0, x1) in zip(boxes, crops):
        painting = paint(np.ascontiguousarray(source[y0:y1, x0:x1]))
        k0, k1, j0, j1 = grown(box, KEPT_RING, new.shape)
        fresh[k0:k1, j0:j1] = painting[k0 - y0:k1 - y0, j0 - x0:j1 - x0]
    return fresh


def grown(box: tuple[int, int, int, int], margin: int, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """The (y0, y1, x0, x1) ``box`` with ``margin`` px on every side, within a frame of ``shape`` (h, w)."""
    y0, y1, x0, x1 = box
    return max(y0 - margin, 0), min(y1 + margin, shape[0]), max(x0 - margin, 0), min(x1 + margin, shape[1])
