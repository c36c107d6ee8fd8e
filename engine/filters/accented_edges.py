"""Accented edges (after Photoshop's Accented Edges: width 2, brightness 38, smoothness 5).

Photoshop's filter brightens (or darkens) the photo along its edges over a lightly simplified copy. Traced as a
gradient band, an edge becomes a soft glow on both of its sides, and every hair of a fur sparkles; drawn as an
artist accents a contour, it is one continuous line on the edge, where there is a form. So:

* the base is the photo lightly flattened by an edge-preserving filter (``smoothness`` sets its reach), so the
  accents sit on a painted surface rather than on the photo's grain;
* the line is the crest of the luma's gradient (smoothed by ``smoothness``), first averaged along the edge tangent
  flow over a few ``width``\\ s (continuous along the contour, as in a flow-based DoG), then cut to a band of about
  ``width`` px across by keeping only what rises above its own blur;
* it is normalised between the 60th and 99th percentiles of the photo's (so the look does not depend on the
  photo's contrast or size) and weighed by how clearly the photo has a form there, and pulls the base towards
  white (brightness above 25: chalk) or towards black (below 25: ink). Photoshop's smoothness 1–15 has no
  published unit; here it is the Gaussian sigma, in px at 1 MP, of the blur before the edges are found.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from ..marks.along_flow import form_strength, smear_along
from ..marks.common import edge_preserving, enlarge, gaussian, luma, magnitude, shrink
from ..marks.flow import edge_tangent_flow
from .registry import register

#: Brightness that leaves the edges unchanged; 0 and 50 push them fully to black and to white.
NEUTRAL_BRIGHTNESS = 25.0

#: Gradients below this percentile of the image's are not edges.
EDGE_FLOOR_PERCENTILE = 60

#: How far (in widths, each way) the gradient is averaged along the flow, and the colour tolerance of the base.
REACH = 3.0
BASE_TOLERANCE = 0.08


def edge_strength(rgb: np.ndarray, width: float, smoothness: float) -> np.ndarray:
    """Edge lines in [0, 1]: about ``width`` px wide on the crests of the strong, coherent edges, 0 on flat areas."""
    grey = luma(rgb)
    smooth = gaussian(grey, smoothness)
    gradient = magnitude(cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3))
    factor = 2.0 if min(grey.shape) >= 32 else 1.0
    small, sigma = shrink(grey, factor), max(1.0, (smoothness + width) / factor)
    flow = edge_tangent_flow(small, sigma, prior=0.2)
    along = smear_along(gradient[..., None], flow, REACH * width)[..., 0]
    crest = np.maximum(along - gaussian(along, max(1.0, width)), 0.0) + 0.25 * along  # the crest, and a little band
    crest *= enlarge(form_strength(small, sigma), grey.shape)
    sample = crest[:: max(1, crest.shape[0] // 256), :: max(1, crest.shape[1] // 256)]
    low, high = np.percentile(sample, [EDGE_FLOOR_PERCENTILE, 99])
    return np.clip((crest - np.float32(low)) / np.float32(max(high - low, 1e-6)), 0.0, 1.0)


@register(
    "accented_edges",
    label="Accented edges",
    help="Continuous chalk (or ink) lines along the contours of the forms, over a lightly flattened copy.",
    params=[
        Param("width", "float", 2.0, "thickness of the accented edges", min=1.0, max=64.0, length=True, mark=True),
        Param("brightness", "float", 38.0, "edge tone: 0 black ink, 25 unchanged, above ~42 white chalk", min=0.0, max=50.0),
        Param("smoothness", "float", 1.0, "blur before the edges are found (Gaussian sigma); also flattens the base",
              min=0.3, max=30.0, length=True, mark=True),
    ],
)
def accented_edges(rgb: np.ndarray, *, width: float, brightness: float, smoothness: float) -> np.ndarray:
    """A lightly flattened copy with continuous lines on its contours pulled towards white or black."""
    amount = np.float32(np.clip(1.5 * (brightness - NEUTRAL_BRIGHTNESS) / NEUTRAL_BRIGHTNESS, -1.0, 1.0))
    base = edge_preserving(rgb, 4.0 * smoothness, BASE_TOLERANCE)
    # Found on a copy shrunk until the line is 2 px wide: the same line, at a cost that does not grow with the image.
    factor = max(1.0, width / 2.0)
    lines = enlarge(edge_strength(shrink(rgb, factor), width / factor, smoothness / factor), rgb.shape)
    edges = (lines * amount)[..., None]
    target = 1.0 - base if amount > 0 else base
    return base + edges * target
