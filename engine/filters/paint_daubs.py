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
from .common import gaussian, luma, planes, row_strips, smooth_at_scale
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
    blurred = smooth_at_scale(gaussian, daubs, max(0.7, size / 4))
    return cv2.addWeighted(daubs, 1.0 + sharpness, blurred, -sharpness, 0.0)


def median(rgb: np.ndarray, k: int) -> np.ndarray:
    """Median over k×k (OpenCV takes floats only up to 5×5, so larger ones go through 8 bits)."""
    if k <= 5:
        return cv2.medianBlur(rgb, k) if min(rgb.shape[:2]) >= k and k > 1 else rgb.copy()
    return cv2.medianBlur((rgb * 255 + 0.5).astype(np.uint8), k).astype(np.float32) / 255


def kuwahara(rgb: np.ndarray, radius: int) -> np.ndarray:
    """Classic Kuwahara: the mean colour of the least varied (in luminance) of the four quadrants.

    A quadrant is the (r+1)² box with the pixel at one of its corners, so one box filter of the
    image padded by r gives all four quadrants' means, as windows shifted by 0 or r. The choice is
    made strip by strip, so that its temporaries stay in cache.
    """
    h, w = rgb.shape[:2]
    padded = cv2.copyMakeBorder(rgb, radius, radius, radius, radius, cv2.BORDER_REFLECT)
    grey = luma(padded)
    means = [corner_mean(p, radius + 1) for p in (grey, grey * grey, *planes(padded))]
    out = np.empty_like(rgb)
    for rows in row_strips(h, w):
        out[rows] = least_varied(means, rows, w, radius)
    return out


def corner_mean(plane: np.ndarray, k: int) -> np.ndarray:
    """Mean over the k×k box whose top-left corner is each pixel."""
    return cv2.boxFilter(plane, -1, (k, k), anchor=(0, 0), borderType=cv2.BORDER_REFLECT)


def least_varied(means: list[np.ndarray], rows: slice, width: int, radius: int) -> np.ndarray:
    """On ``rows``, the colour of the quadrant whose luminance varies least (the first one on ties), rows×width×3.

    ``means`` are the corner means of luma, luma² and the colour planes of the padded image.
    """
    best_var, best = None, None
    for dy, dx in ((radius, radius), (radius, 0), (0, radius), (0, 0)):
        mean, square, *colour = (m[rows.start + dy : rows.stop + dy, dx : dx + width] for m in means)
        var = square - mean * mean
        if best_var is None:
            best_var, best = var, [c.copy() for c in colour]
            continue
        take = var < best_var
        np.copyto(best_var, var, where=take)
        for chosen, plane in zip(best, colour):
            np.copyto(chosen, plane, where=take)
    return np.stack(best, axis=-1)
