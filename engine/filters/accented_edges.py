"""Accented edges (after Photoshop's Accented Edges: width 2, brightness 38, smoothness 5).

The edges of a lightly smoothed luma are found with Sobel, thickened by a grey dilation of
``width``, normalised between their 60th and 99th percentiles (so flat areas and noise stay untouched and
the look does not depend on the photo's contrast or size), and used to pull the photo
towards white (brightness above 25: chalky highlights) or towards black (below 25: inked
outlines). Photoshop's smoothness 1–15 has no published unit; here it is the Gaussian sigma, in
px at 1 MP, of the blur before edge detection.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from ..marks.common import gaussian, luma, magnitude
from .registry import register

#: Brightness that leaves the edges unchanged; 0 and 50 push them fully to black and to white.
NEUTRAL_BRIGHTNESS = 25.0

#: Gradients below this percentile of the image's are not edges.
EDGE_FLOOR_PERCENTILE = 60


def edge_strength(rgb: np.ndarray, width: float, smoothness: float) -> np.ndarray:
    """Edge map in [0, 1]: thick where the smoothed luma changes fast, 0 on flat areas."""
    grey = gaussian(luma(rgb), smoothness)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    k = 2 * max(1, round(width / 2)) + 1
    strength = cv2.dilate(magnitude(gx, gy), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    sample = strength[:: max(1, strength.shape[0] // 256), :: max(1, strength.shape[1] // 256)]
    low, high = np.percentile(sample, [EDGE_FLOOR_PERCENTILE, 99])
    return np.clip((strength - np.float32(low)) / np.float32(max(high - low, 1e-6)), 0.0, 1.0)


@register(
    "accented_edges",
    label="Accented edges",
    help="Edges traced in bright chalk (or dark ink) over the photo.",
    params=[
        Param("width", "float", 2.0, "thickness of the accented edges", min=1.0, max=64.0, length=True, mark=True),
        Param("brightness", "float", 38.0, "edge tone: 0 black ink, 25 unchanged, above ~42 white chalk", min=0.0, max=50.0),
        Param("smoothness", "float", 1.0, "blur before the edges are found (Gaussian sigma)", min=0.3, max=30.0, length=True, mark=True),
    ],
)
def accented_edges(rgb: np.ndarray, *, width: float, brightness: float, smoothness: float) -> np.ndarray:
    """The photo with its edges pulled towards white or black: chalk or ink accents along the contours, flat areas left as they are."""
    amount = np.float32(np.clip(1.5 * (brightness - NEUTRAL_BRIGHTNESS) / NEUTRAL_BRIGHTNESS, -1.0, 1.0))
    edges = (edge_strength(rgb, width, smoothness) * amount)[..., None]
    target = 1.0 - rgb if amount > 0 else rgb
    return rgb + edges * target
