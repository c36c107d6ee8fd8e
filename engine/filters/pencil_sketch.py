"""Pencil sketch (OpenCV's ``cv2.pencilSketch``, colour output: sigma_s 60, sigma_r 0.07, shade 0.05).

OpenCV's colour pencil drawing: domain-transform edges give dark pencil lines, with the photo's
colour kept underneath and ``shade_factor`` setting how bright the drawing is.
Its lines come from per-pixel gradients, so on a big image they fade; ``line_width`` (1 px at
1 MP) runs it on a copy shrunk to that scale and enlarges the drawing, which keeps the look (and
a constant cost) at any size, with lines that are soft when viewed at 100 % on huge images.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from .common import at_scale
from .registry import register


@register(
    "pencil_sketch",
    label="Pencil sketch",
    help="Colour pencil drawing: pencil lines on the photo's washed-out colours (OpenCV pencilSketch).",
    params=[
        Param("sigma_s", "float", 60.0, "spatial extent of the smoothing that finds the lines", min=1.0, max=1000.0, length=True),
        Param("sigma_r", "float", 0.07, "colour difference that counts as an edge", min=0.01, max=1.0),
        Param("shade_factor", "float", 0.05, "brightness of the drawing (0.05: light, on white paper; 0.02, OpenCV's default: dark and smudged)", min=0.0, max=0.1),
        Param("line_width", "float", 1.0, "scale of the pencil lines (1 = OpenCV's)", min=0.1, max=50.0, length=True),
    ],
)
def pencil_sketch(rgb: np.ndarray, *, sigma_s: float, sigma_r: float, shade_factor: float, line_width: float) -> np.ndarray:
    def sketch(image: np.ndarray) -> np.ndarray:
        bgr = cv2.cvtColor(np.round(image * 255).astype(np.uint8), cv2.COLOR_RGB2BGR)
        sigma = float(sigma_s) / max(1.0, line_width)  # sigma_s is in full-size pixels
        _, colour = cv2.pencilSketch(bgr, sigma_s=sigma, sigma_r=float(sigma_r), shade_factor=float(shade_factor))
        return cv2.cvtColor(colour, cv2.COLOR_BGR2RGB).astype(np.float32) / np.float32(255)

    return at_scale(sketch, rgb, line_width)
