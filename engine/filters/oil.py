"""Oil paint: every pixel takes the mean colour of the most common luminance in a brush-sized window.

The intensity mode of GEGL's ``oilify``, written from its description: a histogram of ``levels``
luminance bins over the window; the output is ``Σ w_k mean_k / Σ w_k`` with ``w_k = count_k^exponent``.
Because ``mean_k = S_k / count_k`` this is ``Σ c_k^(e−1) S_k / Σ c_k^e``, one pass over the bins,
each bin a few O(1) box filters. The window is a box applied twice (a tent of radius ``radius``),
which rounds the strokes that a square window would leave.
A bristle relief (streaks of noise smeared along the painted image's edges) gives the strokes some body.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from .common import edge_tangent, luma, planes, shrink, streaks
from .registry import register


@register(
    "oil",
    label="Oil paint",
    help="Flat brush-sized dabs of colour, each the dominant colour under the brush, with a faint bristle relief.",
    params=[
        Param("radius", "float", 8.0, "brush radius", min=1.0, max=64.0, length=True),
        Param("exponent", "int", 8, "how strongly the commonest colour wins (higher = flatter dabs)", min=1, max=20),
        Param("levels", "int", 24, "number of luminance bins", min=4, max=128),
        Param("relief", "float", 0.12, "strength of the bristle texture", min=0.0, max=1.0),
        seed_param("random seed of the bristle texture"),
    ],
)
def oil_paint(rgb: np.ndarray, *, radius: float, exponent: int, levels: int, relief: float, seed: int) -> np.ndarray:
    painted = dominant_colour(rgb, radius, exponent, levels)
    if relief > 0:
        texture = streaks(bristle_directions(painted, radius), 2 * radius, radius / 4, np.random.default_rng(seed))
        painted *= 1.0 + relief * texture[..., None]
    return painted


def bristle_directions(painted: np.ndarray, radius: float) -> np.ndarray:
    """The direction of the painted edges, from a structure tensor as wide as the brush.

    A field that smooth is worked out on a copy shrunk until the radius is 8 px, and enlarged back.
    """
    grey = luma(painted)
    factor = max(1.0, min(radius / 8.0, min(grey.shape) / 16.0))
    tangent = edge_tangent(shrink(grey, factor), max(1.0, 2 * radius / factor))
    return cv2.resize(tangent, grey.shape[::-1], interpolation=cv2.INTER_NEAREST)


def tent(plane: np.ndarray, radius: int) -> np.ndarray:
    """Mean over a tent of half-width 2·``radius``: a box applied twice (float32 out, also for a 0/1 uint8 mask)."""
    size = (2 * radius + 1, 2 * radius + 1)
    once = cv2.boxFilter(plane, cv2.CV_32F, size, borderType=cv2.BORDER_REFLECT)
    return cv2.boxFilter(once, -1, size, borderType=cv2.BORDER_REFLECT)


def dominant_colour(rgb: np.ndarray, radius: float, exponent: int, levels: int) -> np.ndarray:
    """The weighted mean over luminance bins of each bin's mean colour, weights = bin count ^ exponent.

    Worked in strips of rows (with a halo as wide as the window) so that a bin's planes stay in cache.
    """
    half = max(1, int(round(radius / 2)))
    halo, rows = 2 * half, STRIP_ROWS
    out = np.empty_like(rgb)
    for top in range(0, rgb.shape[0], rows):
        start, stop = max(0, top - halo), min(rgb.shape[0], top + rows + halo)
        strip = dominant_colour_strip(rgb[start:stop], half, exponent, levels)
        out[top : top + rows] = strip[top - start : top - start + rows]
    return out


#: Rows per strip in :func:`dominant_colour`.
STRIP_ROWS = 256


def dominant_colour_strip(rgb: np.ndarray, half: int, exponent: int, levels: int) -> np.ndarray:
    bins = np.minimum((luma(rgb) * levels).astype(np.int32), levels - 1).astype(np.uint8)
    colour = planes(rgb)
    numerator = [np.zeros_like(colour[0]) for _ in range(3)]
    denominator = np.zeros_like(colour[0])
    picked = np.empty_like(colour[0])
    for k in np.flatnonzero(np.bincount(bins.ravel(), minlength=levels)):
        mask = bins == k
        count = tent(mask.view(np.uint8), half)
        weight = cv2.pow(count, exponent - 1)  # c^(e-1): multiplies the bin's colour sums
        for c in range(3):
            np.multiply(colour[c], mask, out=picked)
            cv2.accumulateProduct(weight, tent(picked, half), numerator[c])
        cv2.accumulateProduct(weight, count, denominator)
    np.maximum(denominator, np.finfo(np.float32).tiny, out=denominator)
    return np.dstack([n / denominator for n in numerator])
