"""Crystallize: the photo broken into flat polygonal cells, each the mean colour of the pixels it covers.

Voronoi cells around one jittered seed per ``cell``-sized square (Photoshop's crystallize, GEGL's
mosaic without the tile relief). The nearest-seed labels come from OpenCV's distance transform,
the mean colours from ``np.bincount``, so the cost does not depend on the number of cells.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from ..marks.common import planes
from .registry import register


@register(
    "crystallize",
    label="Crystallize",
    help="Flat polygonal cells of the photo's mean colour, like crystals or a stained-glass mosaic.",
    params=[
        Param("cell", "float", 16.0, "cell size", min=2.0, max=256.0, length=True, mark=True),
        seed_param("random seed of the cell layout"),
    ],
)
def crystallize(rgb: np.ndarray, *, cell: float, seed: int) -> np.ndarray:
    """The photo as Voronoi cells around jittered seeds, each filled with the mean colour under it."""
    labels = voronoi_cells(rgb.shape[:2], cell, np.random.default_rng(seed)).ravel()
    counts = np.bincount(labels)
    means = [np.bincount(labels, weights=p.ravel(), minlength=counts.size) / np.maximum(counts, 1) for p in planes(rgb)]
    return np.dstack([m.astype(np.float32)[labels].reshape(rgb.shape[:2]) for m in means])


def voronoi_cells(shape, cell: float, rng: np.random.Generator) -> np.ndarray:
    """Int32 H×W labels of the nearest seed, one seed at a random point of every ``cell``² square."""
    h, w = shape
    rows, cols = int(np.ceil(h / cell)), int(np.ceil(w / cell))
    offsets = rng.random((2, rows, cols))
    ys = np.minimum(((np.arange(rows)[:, None] + offsets[0]) * cell).astype(np.int64), h - 1)
    xs = np.minimum(((np.arange(cols)[None, :] + offsets[1]) * cell).astype(np.int64), w - 1)
    free = np.ones(shape, np.uint8)
    free[ys.ravel(), xs.ravel()] = 0
    _, labels = cv2.distanceTransformWithLabels(free, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    return labels
