"""Soft glow (after GEGL ``softglow``, sharpness 0.85). GEGL's radius 10 and brightness 0.30 are
barely visible on a 1-MP photo, so the defaults here are 20 px at 1 MP and 0.6.

A sigmoid of the luma keeps the highlights, scaled by ``brightness``, blurred into a halo and
screen-blended over the photo: ``1 − (1 − rgb)(1 − glow)``, which is never darker than the photo.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..marks.common import luma, wide_gaussian
from .registry import register

#: Steepness of the highlight sigmoid at sharpness 1 (GIMP's soft-glow gain).
SIGMOID_GAIN = 10.0


@register(
    "soft_glow",
    label="Soft glow",
    help="Highlights bloom into a soft halo, as through a diffusion filter.",
    crops=True,
    params=[
        Param("radius", "float", 20.0, "spread of the glow (Gaussian sigma)", min=0.5, max=200.0, length=True, mark=True),
        Param("brightness", "float", 0.60, "strength of the glow", min=0.0, max=1.0),
        Param("sharpness", "float", 0.85, "how sharply the glow is limited to the highlights", min=0.0, max=1.0),
    ],
)
def soft_glow(rgb: np.ndarray, *, radius: float, brightness: float, sharpness: float) -> np.ndarray:
    """The highlights, blurred into a halo, screen-blended over the photo: a bloom that never darkens it."""
    gain = np.float32(SIGMOID_GAIN * sharpness)
    highlights = np.float32(brightness) / (1.0 + np.exp(-gain * (luma(rgb) - np.float32(0.5))))
    dark = 1.0 - wide_gaussian(np.clip(highlights, 0.0, 1.0), radius)
    return 1.0 - (1.0 - rgb) * dark[..., None]
