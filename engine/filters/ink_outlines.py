"""Ink outlines: the photo redrawn with dark pen lines over a darkened, smeared, high-contrast copy.

After Photoshop's "Ink Outlines" (stroke length, dark and light intensity): the base is the photo
smeared along short diagonal strokes and pushed to higher contrast (shadows deepened by ``dark``,
lights lifted by ``light``); contours are extended-difference-of-Gaussians lines with a tanh
threshold; and the shadows carry diagonal pen strokes (noise smeared along the diagonal,
thresholded by the darkness), so dark areas read as inked, not merely dark.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from ..marks.common import dog_ink, line_blur, luma, planes, value_noise
from .registry import register

#: The colour of the ink.
INK = np.array([0.06, 0.05, 0.08], dtype=np.float32)


@register(
    "ink_outlines",
    label="Ink outlines",
    help="Dark pen contours and diagonal pen strokes in the shadows over a smeared, high-contrast copy.",
    params=[
        Param("stroke_length", "float", 8.0, "length of the diagonal smear and pen strokes", min=1.0, max=128.0, length=True, mark=True),
        Param("line_width", "float", 1.2, "scale of the contour lines", min=0.5, max=16.0, length=True, mark=True),
        Param("dark", "float", 0.4, "how much the shadows are deepened", min=0.0, max=1.0),
        Param("light", "float", 0.2, "how much the lights are lifted", min=0.0, max=1.0),
        seed_param("random seed of the pen strokes"),
    ],
)
def ink_outlines(rgb, *, stroke_length, line_width, dark, light, seed):
    """A smeared, higher-contrast copy of the photo under dark XDoG contours and diagonal pen strokes in the shadows."""
    length = max(1, int(round(stroke_length)))
    smeared = np.dstack([line_blur(plane, length, 3) for plane in planes(rgb)])
    grey = luma(smeared)[..., None]
    base = smeared * (1.0 - dark * (1.0 - grey) ** 2) + light * grey**2 * (1.0 - smeared)
    ink = np.maximum(dog_ink(luma(rgb), line_width, sharpness=80.0), pen_strokes(luma(smeared), length, seed))
    return base + ink[..., None] * (INK - base)


def pen_strokes(grey: np.ndarray, length: int, seed: int) -> np.ndarray:
    """Ink in [0, 1]: fine noise smeared along the diagonal, kept where it is above the local brightness."""
    noise = value_noise(grey.shape, 1.0, np.random.default_rng(seed))
    streaks = line_blur(noise, 2 * length + 1, 3)
    streaks = (streaks - streaks.mean()) / (streaks.std() + 1e-6)  # unit-variance streak field
    return np.clip((0.55 - grey) * 4.0 + streaks * 0.6 - 0.8, 0.0, 1.0)
