"""Value propagate (after GEGL ``value-propagate``, white mode, rate 1).

Each pixel takes the colour of the neighbour with the largest (white mode) or smallest (black
mode) Σ rgb² in a (2·radius+1)² window; radius 1 is GEGL's 3×3 step, and the default grows with
the image so the blotches keep their size relative to the picture. Ties (different colours with
the same Σ rgb² are common in 8-bit photos) go to the pixel itself; at radius 1 they then go to the
pixel's own row, the row above, the row below, and within a row to its own column, left, right.

The window search is separable (rows, then columns) and each 1-D pass is O(log radius): the best
of every run of 2^k pixels is built by doubling, and two overlapping runs cover the window. Only
the key and the flat index of the winning pixel travel; the colours are gathered once at the end.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..marks.common import planes
from .registry import register


def _take(a: np.ndarray, start: int, length: int) -> np.ndarray:
    """The columns ``start`` … ``start + length`` of every row of ``a`` (a view)."""
    return a[:, start:start + length]


def _better(best: list[np.ndarray], other: list[np.ndarray]) -> list[np.ndarray]:
    """Per pixel, ``other`` where its key (item 0) is strictly larger, else ``best`` (ties keep best)."""
    wins = other[0] > best[0]
    return [np.where(wins, o, b) for o, b in zip(other, best)]


def _row_best(stack: list[np.ndarray], radius: int) -> list[np.ndarray]:
    """Best of each pixel's 1-D window [x − r, x + r] along axis 1 (key first, then what it carries)."""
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
    crops=True,
    params=[
        Param("mode", "choice", "white", "which values spread: the brightest or the darkest", choices=("white", "black")),
        Param("radius", "int", 3, "how far a value spreads (1 = GEGL's 3×3 step)", min=1, max=64, length=True, mark=True),
        Param("rate", "float", 1.0, "blend from the photo (0) to the propagated result (1)", min=0.0, max=1.0),
    ],
)
def value_propagate(rgb: np.ndarray, *, mode: str, radius: int, rate: float) -> np.ndarray:
    """Each pixel takes the colour of the brightest (or darkest) pixel of its window, mixed with the photo by ``rate``: spreading blotches."""
    h, w = rgb.shape[:2]
    r, g, b = planes(rgb)
    key = r * r + g * g + b * b
    if mode == "black":
        key = -key
    index = np.arange(h * w, dtype=np.int32).reshape(h, w)
    rows = _row_best([key, index], radius)
    winner = _row_best([a.T for a in rows], radius)[1].T
    out = rgb.reshape(-1, 3)[winner]
    if rate < 1.0:
        out = rgb + np.float32(rate) * (out - rgb)
    return out
