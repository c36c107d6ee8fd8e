"""Pencil sketch (OpenCV's ``cv2.pencilSketch``, colour output: sigma_s 60, sigma_r 0.07, shade 0.02).

OpenCV's colour pencil drawing: domain-transform edges give dark pencil lines, with the photo's
colour kept underneath and ``shade_factor`` setting how much of its tone shows through.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from .registry import register


@register(
    "pencil_sketch",
    label="Pencil sketch",
    help="Colour pencil drawing: pencil lines on the photo's washed-out colours (OpenCV pencilSketch).",
    params=[
        Param("sigma_s", "float", 60.0, "spatial extent of the smoothing that finds the lines", min=1.0, max=1000.0, length=True),
        Param("sigma_r", "float", 0.07, "colour difference that counts as an edge", min=0.01, max=1.0),
        Param("shade_factor", "float", 0.02, "how much of the photo's tone shows", min=0.0, max=0.1),
    ],
)
def pencil_sketch(rgb: np.ndarray, *, sigma_s: float, sigma_r: float, shade_factor: float) -> np.ndarray:
    bgr = cv2.cvtColor(np.round(rgb * 255).astype(np.uint8), cv2.COLOR_RGB2BGR)
    _, colour = cv2.pencilSketch(bgr, sigma_s=float(sigma_s), sigma_r=float(sigma_r), shade_factor=float(shade_factor))
    return cv2.cvtColor(colour, cv2.COLOR_BGR2RGB).astype(np.float32) / np.float32(255)
