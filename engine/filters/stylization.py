"""Stylization (OpenCV's ``cv2.stylization``: sigma_s 60, sigma_r 0.45), rebuilt from its parts.

``cv2.stylization`` smooths with the domain-transform normalised-convolution filter (Gastal and
Oliveira 2011) and multiplies the result by ``1 − Σ_c |∇ result_c|`` (3×3 Sobel per channel), which
darkens its edges into ink lines. The same smoothing from ``cv2.ximgproc.dtFilter`` is much faster than the
photo module's, so it is used instead.
The 3×3 Sobel makes lines about 2 px wide at any size; ``edge_width`` (1 px at 1 MP) computes the
darkening on a copy shrunk to that scale, so big images get proportionally wide lines.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from ..marks.common import at_scale, magnitude, planes
from .registry import register


def edge_darkening(rgb: np.ndarray) -> np.ndarray:
    """``1 − Σ_c |Sobel(rgb_c)|``: 1 on flat areas, falling to 0 and below across strong edges."""
    total = np.zeros(rgb.shape[:2], np.float32)
    for p in planes(rgb):
        total += magnitude(cv2.Sobel(p, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(p, cv2.CV_32F, 0, 1, ksize=3))
    return 1.0 - total


@register(
    "stylization",
    label="Stylization",
    help="Flat, smoothed colour regions with dark edges, like a watercolour cartoon (OpenCV stylization).",
    crops=True,
    params=[
        Param("sigma_s", "float", 60.0, "spatial extent of the smoothing", min=1.0, max=1000.0, length=True, mark=True),
        Param("sigma_r", "float", 0.45, "how different colours may be and still be smoothed together", min=0.01, max=1.0),
        Param("edge_width", "float", 1.0, "scale of the dark edge lines (1 = OpenCV's)", min=0.1, max=50.0, length=True, mark=True),
    ],
)
def stylization(rgb: np.ndarray, *, sigma_s: float, sigma_r: float, edge_width: float) -> np.ndarray:
    """Edge-preserving smoothing darkened by its own gradients, as ``cv2.stylization`` does: flat colour regions with ink-like edges."""
    smooth = cv2.ximgproc.dtFilter(rgb, rgb, float(sigma_s), float(sigma_r), mode=cv2.ximgproc.DTF_NC, numIters=3)
    return smooth * at_scale(edge_darkening, smooth, edge_width)[..., None]
