"""Pointillize (after Photoshop's Pointillize, cell 5 on the paper's ~0.2-MP images: 12 px at 1 MP).

Round dots, one at a random point of every ``cell``² square, each the mean colour of the photo
over its Voronoi cell, on a plain background. The distance to the nearest dot centre comes from
OpenCV's distance transform, so the cost does not depend on the number of dots; the dot edge is
antialiased over one pixel from that distance.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from ..marks.common import planes
from ..marks.strokes import stroke_centres
from .registry import register


@register(
    "pointillize",
    label="Pointillize",
    help="The photo as round dots of its colours on a white (or chosen grey) ground.",
    params=[
        Param("cell", "float", 12.0, "spacing of the dots", min=2.0, max=256.0, length=True, mark=True),
        Param("dot_size", "float", 0.45, "dot radius as a fraction of the spacing", min=0.1, max=1.0),
        Param("background", "float", 1.0, "grey level of the ground between the dots", min=0.0, max=1.0),
        seed_param("random seed of the dot layout"),
    ],
)
def pointillize(rgb: np.ndarray, *, cell: float, dot_size: float, background: float, seed: int) -> np.ndarray:
    """Round dots on a plain ground, one per jittered cell, each the mean colour of its Voronoi cell, antialiased at the rim."""
    shape = rgb.shape[:2]
    ys, xs = stroke_centres(shape, cell, np.random.default_rng(seed))
    free = np.ones(shape, np.uint8)
    free[ys, xs] = 0
    distance, labels = cv2.distanceTransformWithLabels(free, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    labels = labels.ravel()
    counts = np.maximum(np.bincount(labels), 1)
    alpha = np.clip(np.float32(dot_size * cell + 0.5) - distance, 0.0, 1.0)
    ground = np.float32(background)
    out = []
    for p in planes(rgb):
        mean = (np.bincount(labels, weights=p.ravel(), minlength=counts.size) / counts).astype(np.float32)
        out.append(ground + alpha * (mean[labels].reshape(shape) - ground))
    return np.dstack(out)
