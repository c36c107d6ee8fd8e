"""Value propagate (after GEGL ``value-propagate``, white mode, rate 1).

Each pixel takes the colour of the neighbour with the largest (white mode) or smallest (black
mode) Σ rgb² in a (2·radius+1)² window; radius 1 is GEGL's 3×3 step, and the default grows with
the image so the blotches keep their size relative to the picture. Ties (different colours with
the same Σ rgb² are common in 8-bit photos) go to the pixel itself; at radius 1 they then go to the
pixel's own row, the row above, the row below, and within a row to its own column, left, right.

The window search is separable (rows, then columns) and each 1-D pass is O(log radius): the best
of every run of 2^k pixels is built by doubling, and two overlapping runs cover the window.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from .registry import register


def _take(a: np.ndarray, start: int, length: int) -> np.ndarray:
    return a[:, start:start + length]


def _better(best: list[np.ndarray], other: list[np.ndarray]) -> list[np.ndarray]:
    """Per pixel, ``other`` where its key (item 0) is strictly larger, else ``best`` (ties keep best)."""
    wins = other[0] > best[0]
    return [np.where(wins, o, b) for o, b in zip(other, best)]


def _row_best(stack: list[np.ndarray], radius: int) -> list[np.ndarray]:
    """Best of each pixel's 1-D window [x − r, x + r] along axis 1 (key first, then colour planes)."""
    width = stack[0].shape[1]
    padded = [np.pad(a, ((0, 0), (radius, radius)), mode="edge") for a in stack]
    run, span = padded, 1
    while 2 * span <= 2 * radius + 1:
        n = run[0].shape[1] - span
        run = _better([_take(a, 0, n) for a in run], [_take(a, span, n) for a in run])
        span *= 2
    # run[i] covers padded[i : i + span]; the window of x is padded[x : x + 2r + 1].
    window = _better([_take(a, 0, width) for a in run], [_take(a, 2 * radius + 1 - span, width) for a in run])
    centre = [_take(a, radius, width) for a in padded]
    return _better(centre, window)


@register(
    "value_propagate",
    label="Value propagate",
    help="Bright (or dark) values spread into their neighbours: blotchy, blocky highlights.",
    params=[
        Param("mode", "choice", "white", "which values spread: the brightest or the darkest", choices=("white", "black")),
        Param("radius", "int", 3, "how far a value spreads (1 = GEGL's 3×3 step)", min=1, max=64, length=True),
        Param("rate", "float", 1.0, "blend from the photo (0) to the propagated result (1)", min=0.0, max=1.0),
    ],
)
def value_propagate(rgb: np.ndarray, *, mode: str, radius: int, rate: float) -> np.ndarray:
    planes = [np.ascontiguousarray(rgb[..., c]) for c in range(3)]
    key = planes[0] ** 2 + planes[1] ** 2 + planes[2] ** 2
    if mode == "black":
        key = -key
    rows = _row_best([key, *planes], radius)
    columns = _row_best([a.T for a in rows], radius)
    out = np.dstack([a.T for a in columns[1:]])
    if rate < 1.0:
        out = rgb + np.float32(rate) * (out - rgb)
    return out
