"""Value propagate (after GEGL ``value-propagate``, white mode, rate 1).

Each pixel takes the colour of the neighbour with the largest (white mode) or smallest (black
mode) Σ rgb² around it. Radius 1 is GEGL's 3×3 step exactly: ties (different colours with the same
Σ rgb² are common in 8-bit photos) go to the pixel itself, then to its own row, the row above, the
row below, and within a row to its own column, left, right.

GEGL repeated gives square blotches, axis-aligned blocks that read as a digital artefact. Larger
radii here spread over a round window whose reach varies from pixel to pixel with smooth noise
(between a half and the whole ``radius``), so bright (or dark) values spill into blotches with
irregular, rounded outlines, like drops of paint. The default grows with the image so the
blotches keep their size relative to the picture. The search is grey dilation of one packed number
per pixel (the quantised key above the pixel's flat index, exact in float64, so the winner's colour
is gathered once at the end), by 3×3 squares and crosses in turn, which grow an octagon one pixel a
step; each pixel keeps the step its reach asks for.
"""

from __future__ import annotations

import numpy as np

import cv2

from ..params import Param, seed_param
from ..marks.common import planes, value_noise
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
    help="Bright (or dark) values spread into their neighbours: round, irregular blotches of light.",
    crops=False,  # the blotches' noise is laid over the whole frame: a crop would draw other blotches
    params=[
        Param("mode", "choice", "white", "which values spread: the brightest or the darkest", choices=("white", "black")),
        Param("radius", "int", 3, "how far a value spreads (1 = GEGL's 3×3 step)", min=1, max=64, length=True, mark=True),
        Param("rate", "float", 1.0, "blend from the photo (0) to the propagated result (1)", min=0.0, max=1.0),
        seed_param("random seed of the blotches' outlines"),
    ],
)
def value_propagate(rgb: np.ndarray, *, mode: str, radius: int, rate: float, seed: int) -> np.ndarray:
    """Each pixel takes the colour of the brightest (or darkest) pixel of its window, mixed with the photo by ``rate``: spreading blotches."""
    h, w = rgb.shape[:2]
    r, g, b = planes(rgb)
    key = r * r + g * g + b * b
    if mode == "black":
        key = -key
    if radius <= 1:
        index = np.arange(h * w, dtype=np.int32).reshape(h, w)
        rows = _row_best([key, index], 1)
        winner = _row_best([a.T for a in rows], 1)[1].T
    else:
        winner = round_spread(key, radius, np.random.default_rng(seed))
    out = rgb.reshape(-1, 3)[winner]
    if rate < 1.0:
        out = rgb + np.float32(rate) * (out - rgb)
    return out


#: Bits of the flat pixel index in the packed number (images up to 2^30 pixels); the key takes the bits above.
INDEX_BITS = 30
KEY_LEVELS = 2**22

#: The least reach of a pixel, as a share of the radius.
LEAST_REACH = 0.5

#: 3×3 square and cross: dilating by them in turn grows an octagon, the roundest shape of small steps.
SQUARE = np.ones((3, 3), np.uint8)
CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


def round_spread(key: np.ndarray, radius: int, rng) -> np.ndarray:
    """Int H×W flat index of the pixel with the largest ``key`` within each pixel's own reach (a round window, from
    half of ``radius`` to all of it, by smooth noise). Ties go to the larger index."""
    h, w = key.shape
    low, high = float(key.min()), float(key.max())
    levels = np.floor((key - low) / max(high - low, 1e-12) * (KEY_LEVELS - 1)).astype(np.float64)
    packed = levels * float(2**INDEX_BITS) + np.arange(h * w, dtype=np.float64).reshape(h, w)
    reach = radius * (LEAST_REACH + (1.0 - LEAST_REACH) * value_noise((h, w), max(2.0, 2.0 * radius), rng))
    best = packed
    for step in range(1, radius + 1):
        packed = cv2.dilate(packed, SQUARE if step % 2 else CROSS, borderType=cv2.BORDER_REPLICATE)
        np.copyto(best, packed, where=reach >= step - 0.5)
    return (best - np.floor(best / float(2**INDEX_BITS)) * float(2**INDEX_BITS)).astype(np.int64)
