"""Oil paint: every pixel takes the mean colour of the most common luminance in a brush-sized window.

The intensity mode of GEGL's ``oilify``, written from its description: a histogram of ``levels``
luminance bins over the window; the output is ``Σ w_k mean_k / Σ w_k`` with ``w_k = count_k^exponent``.
Because ``mean_k = S_k / count_k`` this is ``Σ c_k^(e−1) S_k / Σ c_k^e``, one pass over the bins,
each bin a few O(1) box filters. The window is a box applied twice (a tent of radius ``radius``),
which rounds the strokes that a square window would leave.
A bristle relief (streaks of noise smeared along the image's edges) gives the strokes some body.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from .common import box, gaussian, luma, planes, value_noise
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
        Param("seed", "int", 0, "random seed of the bristle texture", min=0, max=2**31 - 1),
    ],
)
def oil_paint(rgb: np.ndarray, *, radius: float, exponent: int, levels: int, relief: float, seed: int) -> np.ndarray:
    painted = dominant_colour(rgb, radius, exponent, levels)
    if relief > 0:
        painted *= 1.0 + relief * bristles(luma(painted), radius, seed)[..., None]
    return painted


def tent(plane: np.ndarray, radius: int) -> np.ndarray:
    return box(box(plane, radius), radius)


def dominant_colour(rgb: np.ndarray, radius: float, exponent: int, levels: int) -> np.ndarray:
    """The weighted mean over luminance bins of each bin's mean colour, weights = bin count ^ exponent."""
    half = max(1, int(round(radius / 2)))
    bins = np.minimum((luma(rgb) * levels).astype(np.int32), levels - 1)
    colour = planes(rgb)
    numerator = [np.zeros_like(colour[0]) for _ in range(3)]
    denominator = np.zeros_like(colour[0])
    for k in np.flatnonzero(np.bincount(bins.ravel(), minlength=levels)):
        mask = (bins == k).astype(np.float32)
        count = tent(mask, half)
        weight = cv2.pow(count, exponent - 1)  # c^(e-1): multiplies the bin's colour sums
        for c in range(3):
            numerator[c] += weight * tent(mask * colour[c], half)
        denominator += weight * count
    np.maximum(denominator, np.finfo(np.float32).tiny, out=denominator)
    return np.dstack([n / denominator for n in numerator])


def bristles(grey: np.ndarray, radius: float, seed: int) -> np.ndarray:
    """A zero-mean relief in about [−0.5, 0.5]: fine noise smeared along the local edge direction.

    The edge direction is quantised to 4 orientations; each orientation's streaks are a line blur of
    the noise, and every pixel picks the one whose direction matches its edges (the structure tensor).
    """
    rng = np.random.default_rng(seed)
    noise = value_noise(grey.shape, max(1.0, radius / 4), rng) - 0.5
    length = max(3, int(round(2 * radius)) | 1)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    sigma = max(1.0, 2 * radius)
    jxx, jyy, jxy = gaussian(gx * gx, sigma), gaussian(gy * gy, sigma), gaussian(gx * gy, sigma)
    # where the photo has no edges to follow, strokes fall back to one diagonal, as a painter's would
    bias = 0.5 * float(np.median(jxx + jyy)) + 1e-6
    jxx, jyy, jxy = jxx + bias, jyy + bias, jxy - bias
    # angle of the edge tangent (perpendicular to the dominant gradient), in [0, pi)
    tangent = (0.5 * np.arctan2(2 * jxy, jxx - jyy) + np.pi / 2) % np.pi
    orientation = np.round(tangent / (np.pi / 4)).astype(np.int32) % 4
    relief = np.zeros_like(grey)
    for k, streaks in enumerate(line_blurs(noise, length)):
        relief = np.where(orientation == k, streaks, relief)
    return relief * 2.5


def line_blurs(plane: np.ndarray, length: int) -> list[np.ndarray]:
    """Mean along lines of ``length`` px at 0°, 45°, 90° and 135° (0° runs along x)."""
    eye = np.eye(length, dtype=np.float32) / length
    return [
        cv2.blur(plane, (length, 1), borderType=cv2.BORDER_REFLECT),
        cv2.filter2D(plane, -1, eye[::-1].copy(), borderType=cv2.BORDER_REFLECT),
        cv2.blur(plane, (1, length), borderType=cv2.BORDER_REFLECT),
        cv2.filter2D(plane, -1, eye, borderType=cv2.BORDER_REFLECT),
    ]
