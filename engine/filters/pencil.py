"""Coloured pencil: tonal cross-hatching in the image's colours on white paper, with pencilled contours.

Tone is built the way an illustrator builds it: the lightest tones are bare paper, and each darker
band of tone adds one more layer of parallel strokes at a new angle (``angle``, then ``angle − 90``,
``angle − 45``, ``angle + 45``); inside a layer the strokes thicken as the tone darkens. Strokes
waver slightly, vary in pressure and catch the paper's tooth. Each stroke takes the local colour
of the photo, so the hatching is tinted; contours come from an extended difference of Gaussians.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from .common import dog_ink, gaussian, luma, value_noise
from .registry import register

#: Slightly warm drawing paper.
PAPER = np.array([0.98, 0.97, 0.94], dtype=np.float32)

#: Each layer's angle relative to the first one, in degrees.
LAYER_TURNS = (0.0, -90.0, -45.0, 45.0)


@register(
    "pencil",
    label="Coloured pencil",
    help="Cross-hatched coloured pencil: more layers of tinted strokes where the photo is darker, on white paper.",
    params=[
        Param("period", "float", 7.0, "distance between hatch strokes", min=2.0, max=64.0, length=True),
        Param("angle", "float", 45.0, "angle of the first hatch layer, degrees anticlockwise from horizontal", min=-180.0, max=180.0),
        Param("layers", "int", 3, "most hatch layers, in the darkest tones", min=1, max=len(LAYER_TURNS)),
        Param("outline", "float", 0.8, "strength of the pencilled contours", min=0.0, max=1.0),
        Param("outline_width", "float", 1.5, "scale of the contours", min=0.5, max=16.0, length=True),
        Param("saturation", "float", 1.3, "colour saturation of the pencils", min=0.0, max=3.0),
        Param("seed", "int", 0, "random seed of the stroke wobble, pressure and paper tooth", min=0, max=2**31 - 1),
    ],
)
def pencil(rgb, *, period, angle, layers, outline, outline_width, saturation, seed):
    rng = np.random.default_rng(seed)
    shape = rgb.shape[:2]
    colour = pencil_colours(rgb, period, saturation)
    darkness = tone(rgb, period)
    tooth = 0.65 + 0.35 * value_noise(shape, 1.0, rng)
    bare = np.ones(shape, np.float32)  # fraction of paper no stroke covers
    for i in range(layers):
        strength = np.clip((darkness - (i + 0.5) / (layers + 1)) * (layers + 1), 0.0, 1.0)
        bare *= 1.0 - tooth * strength * hatch(shape, angle + LAYER_TURNS[i], period, strength, rng)
    lines = outline * dog_ink(luma(rgb), outline_width)
    cover = 1.0 - bare * (1.0 - lines)
    return PAPER + cover[..., None] * (colour - PAPER)


def pencil_colours(rgb: np.ndarray, period: float, saturation: float) -> np.ndarray:
    """The local colour of the photo, as the pencil that draws it: a little darker and more saturated."""
    local = gaussian(rgb, period / 2)
    grey = luma(local)[..., None]
    return np.clip(grey + saturation * (local - grey), 0.0, 1.0) * 0.9


def tone(rgb: np.ndarray, period: float) -> np.ndarray:
    """Darkness in [0, 1] at the scale of a stroke, stretched to the photo's own range (2nd–98th percentile)."""
    dark = 1.0 - luma(gaussian(rgb, period / 3))
    low, high = np.percentile(dark[::4, ::4], (2, 98))
    return np.clip((dark - low) / max(high - low, 1e-3), 0.0, 1.0)


def hatch(shape, angle: float, period: float, strength: np.ndarray, rng) -> np.ndarray:
    """Coverage in [0, 1] of one layer of parallel strokes at ``angle`` (degrees, anticlockwise on screen).

    ``strength`` widens the strokes from a fine line to most of the period. The across-stroke
    coordinate u and the along-stroke coordinate v are linear in x and y (one broadcast sum each).
    Smooth noise added to u makes the strokes waver; every stroke line gets its own pressure and is
    broken into dashes of its own length and offset, which taper off at both ends.
    """
    h, w = shape
    theta = np.deg2rad(angle)
    sin, cos = np.float32(np.sin(theta)), np.float32(np.cos(theta))
    y, x = np.arange(h, dtype=np.float32)[:, None], np.arange(w, dtype=np.float32)[None, :]
    u = (x * sin + y * cos) / np.float32(period) + 0.15 * value_noise(shape, 6 * period, rng)
    line = np.floor(u)
    distance = np.abs(u - line - 0.5) * period  # px from the stroke's centre line
    stroke = np.clip(period * (0.1 + 0.25 * strength) - distance + 0.5, 0.0, 1.0)
    lowest = int(line.min())
    index = (line - lowest).astype(np.intp)
    tables = rng.random((3, int(index.max()) + 1), dtype=np.float32)  # pressure, dash length, offset per line
    per_line = [table[index] for table in tables]
    along = (x * cos - y * sin) / (np.float32(period) * (6 + 10 * per_line[1])) + per_line[2]
    taper = np.clip(np.minimum(along - np.floor(along), np.ceil(along) - along) * 8.0, 0.0, 1.0)
    return stroke * taper * (0.55 + 0.45 * per_line[0])

