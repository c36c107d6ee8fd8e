"""Photocopy: black toner on white paper where the photo is darker than its surroundings or very dark.

After GEGL's ``photocopy``, written from its description: the ratio of a small and a large blur
of the luminance finds the places darker than their neighbourhood; the ramp that turns them to
black is set from the data so that the fraction ``black`` of them is full black. Solid shadows
(luminance below ``fill``) print black too, as on a real copier; everything else is paper.
A little noise on the threshold roughens the toner's edges and leaves a few specks.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from ..marks.common import black_ramp, gaussian, luma, relative_darkening, value_noise
from .registry import register


@register(
    "photocopy",
    label="Photocopy",
    help="High-contrast black toner on white paper: edges and deep shadows print, the rest is blank.",
    params=[
        Param("mask_radius", "float", 16.0, "size of the neighbourhood an edge is compared with", min=1.0, max=200.0, length=True, mark=True),
        Param("sharpness", "float", 0.5, "how fine the printed lines are", min=0.0, max=1.0),
        Param("black", "float", 0.2, "fraction of the darkened pixels that print full black", min=0.01, max=1.0),
        Param("fill", "float", 0.18, "luminance below which shadows print solid black", min=0.0, max=1.0),
        seed_param("random seed of the toner roughness"),
    ],
)
def photocopy(rgb: np.ndarray, *, mask_radius: float, sharpness: float, black: float, fill: float, seed: int) -> np.ndarray:
    """Black toner where the photo is darker than its neighbourhood or deep in shadow, white paper elsewhere, with rough toner edges."""
    grey = luma(rgb)
    small = max(0.5, 0.3 * mask_radius * (1.0 - sharpness))
    toner = black_ramp(relative_darkening(grey, small, 0.3 * mask_radius), black)
    toner = np.maximum(toner, np.clip((fill - gaussian(grey, small)) / 0.04 + 0.5, 0.0, 1.0))
    rough = value_noise(grey.shape, max(1.0, 0.1 * mask_radius), np.random.default_rng(seed))
    ink = np.clip((toner - 0.3 - 0.35 * (rough - 0.5)) * 6.0, 0.0, 1.0)  # near-binary toner
    return np.repeat((1.0 - ink)[..., None], 3, axis=2)

