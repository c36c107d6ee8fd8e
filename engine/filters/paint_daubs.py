"""Paint daubs: the photo redone in flat daubs of paint that follow the forms, with crisp edges between them.

Photoshop's "Paint Daubs" has no published algorithm; this is its nearest open relative, the
anisotropic Kuwahara filter (:mod:`..marks.kuwahara`: each pixel takes the mean colour of the most
uniform sectors of an ellipse laid along the edges, which flattens detail into elongated daubs
without blurring their borders), then an unsharp mask for Photoshop's "sharpness".
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from ..marks.common import gaussian, smooth_at_scale
from ..marks.kuwahara import anisotropic_kuwahara
from .registry import register


@register(
    "paint_daubs",
    label="Paint daubs",
    help="Flat daubs of paint stretched along the forms, with crisp borders (anisotropic Kuwahara + sharpening).",
    params=[
        Param("size", "float", 14.0, "daub size (the radius of the filter's ellipses)", min=2.0, max=128.0, length=True, mark=True),
        Param("sharpness", "float", 0.3, "unsharp-mask strength on the daubs' borders", min=0.0, max=4.0),
    ],
)
def paint_daubs(rgb: np.ndarray, *, size: float, sharpness: float) -> np.ndarray:
    """The anisotropic Kuwahara filter's elongated flat daubs, their borders sharpened by an unsharp mask."""
    daubs = anisotropic_kuwahara(rgb, max(1.0, size))
    blurred = smooth_at_scale(gaussian, daubs, max(0.7, size / 4))
    return cv2.addWeighted(daubs, 1.0 + sharpness, blurred, -sharpness, 0.0)
