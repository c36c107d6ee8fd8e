"""Paint daubs: the photo redone in small rounded daubs of flat paint with crisp edges between them.

Photoshop's "Paint Daubs" has no published algorithm; this is its nearest open relative, a
median (which rounds detail into blobs) followed by the classic Kuwahara filter (each pixel
takes the mean colour of whichever of its four (r+1)² quadrants is most uniform, which flattens
the blobs without blurring their borders), then an unsharp mask for Photoshop's "sharpness".
Every quadrant statistic is one O(1) box filter with a shifted anchor.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from .common import gaussian, luma, planes
from .registry import register


@register(
    "paint_daubs",
    label="Paint daubs",
    help="Small flat daubs of paint with crisp borders (median + Kuwahara + sharpening).",
    params=[
        Param("size", "float", 10.0, "daub size", min=2.0, max=128.0, length=True),
        Param("sharpness", "float", 0.7, "unsharp-mask strength on the daubs' borders", min=0.0, max=4.0),
    ],
)
def paint_daubs(rgb: np.ndarray, *, size: float, sharpness: float) -> np.ndarray:
    blobs = median(rgb, int(round(size)) | 1)
    daubs = kuwahara(blobs, max(1, int(round(size / 2))))
    return daubs + sharpness * (daubs - gaussian(daubs, max(0.7, size / 4)))


def median(rgb: np.ndarray, k: int) -> np.ndarray:
    """Median over k×k (OpenCV takes floats only up to 5×5, so larger ones go through 8 bits)."""
    if k <= 5:
        return cv2.medianBlur(rgb, k) if min(rgb.shape[:2]) >= k and k > 1 else rgb.copy()
    return cv2.medianBlur((rgb * 255 + 0.5).astype(np.uint8), k).astype(np.float32) / 255


def kuwahara(rgb: np.ndarray, radius: int) -> np.ndarray:
    """Classic Kuwahara: the mean colour of the least varied (in luminance) of the four quadrants."""
    k = radius + 1
    colour, grey = planes(rgb), luma(rgb)
    square = grey * grey
    best_var = None
    out = [np.empty_like(c) for c in colour]
    for anchor in ((0, 0), (radius, 0), (0, radius), (radius, radius)):
        mean = quadrant_mean(grey, k, anchor)
        var = quadrant_mean(square, k, anchor) - mean * mean
        take = np.ones_like(var, bool) if best_var is None else var < best_var
        best_var = var if best_var is None else np.where(take, var, best_var)
        for c, plane in enumerate(colour):
            np.copyto(out[c], quadrant_mean(plane, k, anchor), where=take)
    return np.dstack(out)


def quadrant_mean(plane: np.ndarray, k: int, anchor: tuple[int, int]) -> np.ndarray:
    return cv2.boxFilter(plane, -1, (k, k), anchor=anchor, borderType=cv2.BORDER_REFLECT)
