"""Cartoon: flat bands of colour with dark outlines, as in a comic or an animation cel.

Winnemöller et al.'s real-time video abstraction, written from the paper, with GEGL ``cartoon``'s
outlines: the colours are flattened by an edge-preserving smoothing, the luminance is soft-
quantised into ``bands`` (a tanh step, chroma kept), and the outlines darken where a small blur
of the luminance is darker than a large one, on a ramp set so that the fraction ``black`` of
those pixels is full black. As in Winnemöller et al., the step's sharpness follows the luminance
gradient: crisp where the photo has an edge, soft in a smooth sky, where a hard step would draw a
contour that is in no object.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from .common import black_ramp, edge_preserving, gaussian, luma, relative_darkening
from .registry import register


@register(
    "cartoon",
    label="Cartoon",
    help="Flat colour bands with bold dark outlines, like a comic.",
    params=[
        Param("smoothing", "float", 20.0, "extent of the colour flattening", min=1.0, max=400.0, length=True),
        Param("bands", "int", 5, "number of luminance bands", min=2, max=32),
        Param("mask_radius", "float", 7.0, "scale of the outlines", min=1.0, max=100.0, length=True),
        Param("black", "float", 0.2, "fraction of the outline pixels that are full black", min=0.01, max=1.0),
    ],
)
def cartoon(rgb: np.ndarray, *, smoothing: float, bands: int, mask_radius: float, black: float) -> np.ndarray:
    flat = edge_preserving(rgb, smoothing, 0.3)
    banded = quantise_luminance(flat, bands, smoothing / 2)
    return banded * (1.0 - outlines(luma(rgb), mask_radius, black))[..., None]


#: Sharpness of the band step (tanh slope, per band) where the luminance is flat, and at an edge.
SOFTEST, SHARPEST = 2.0, 24.0


def quantise_luminance(rgb: np.ndarray, bands: int, reach: float) -> np.ndarray:
    """Luminance soft-snapped to ``bands`` levels (colours scaled to match, so chroma is kept).

    The step is sharpest where the luminance changes by a band or more within ``reach`` px, and
    softest where it is flat. The scale is capped where it would push a channel past 1: a bright
    sky keeps its hue instead of burning out to a white blotch.
    """
    grey = luma(rgb)
    step = 1.0 / bands
    nearest = (np.floor(grey / step) + 0.5) * step
    slope = cv2.magnitude(cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)) / 8
    edge = np.minimum(gaussian(slope, 1.0) * (reach / step), 1.0)
    sharpness = SOFTEST + (SHARPEST - SOFTEST) * edge
    snapped = nearest + 0.5 * step * np.tanh(sharpness * (grey - nearest) / step) / np.tanh(0.5 * sharpness)
    scale = np.minimum(snapped / np.maximum(grey, 1e-3), 1.0 / np.maximum(rgb.max(axis=2), 1e-3))
    return rgb * scale[..., None]


def outlines(grey: np.ndarray, mask_radius: float, black: float) -> np.ndarray:
    """Outline darkness in [0, 1]: where a blur of ``grey`` is darker than a wider blur."""
    return black_ramp(relative_darkening(grey, 0.15 * mask_radius, 0.5 * mask_radius), black) ** 2
