"""Coloured pencil: tonal cross-hatching in the image's colours on white paper, with pencilled contours.

Tone is built the way an illustrator builds it: the lightest tones are bare paper, and each darker
band of tone adds one more layer of parallel strokes at a new angle (``angle``, then ``angle − 90``,
``angle − 45``, ``angle + 45``); inside a layer the strokes thicken as the tone darkens. Strokes
waver slightly, vary in pressure and catch the paper's tooth. Each stroke takes the local colour
of the photo, so the hatching is tinted; contours come from an extended difference of Gaussians.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from .common import dog_ink, gaussian, luma, row_strips, smooth_at_scale, value_noise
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
        seed_param("random seed of the stroke wobble, pressure and paper tooth"),
    ],
)
def pencil(rgb, *, period, angle, layers, outline, outline_width, saturation, seed):
    rng = np.random.default_rng(seed)
    shape = rgb.shape[:2]
    colour = pencil_colours(rgb, period, saturation)
    darkness = tone(rgb, period)
    tooth = 0.65 + 0.35 * value_noise(shape, 1.0, rng)
    hatches = [Hatch(shape, angle + LAYER_TURNS[i], period, rng) for i in range(layers)]
    lines = outline * dog_ink(luma(rgb), outline_width)
    out = np.empty_like(rgb)
    for rows in row_strips(*shape):
        bare = np.ones_like(tooth[rows])  # fraction of paper no stroke covers
        for i, layer in enumerate(hatches):
            strength = np.clip((darkness[rows] - (i + 0.5) / (layers + 1)) * (layers + 1), 0.0, 1.0)
            bare *= 1.0 - tooth[rows] * strength * layer.coverage(rows, strength)
        cover = 1.0 - bare * (1.0 - lines[rows])
        out[rows] = PAPER + cover[..., None] * (colour[rows] - PAPER)
    return out


def pencil_colours(rgb: np.ndarray, period: float, saturation: float) -> np.ndarray:
    """The local colour of the photo, as the pencil that draws it: a little darker and more saturated.

    A field this smooth is worked out at a reduced resolution on large images and enlarged.
    """

    def saturated(image, sigma):
        local = gaussian(image, sigma)
        grey = luma(local)[..., None]
        return np.clip(grey + saturation * (local - grey), 0.0, 1.0) * 0.9

    return smooth_at_scale(saturated, rgb, period / 2)


def tone(rgb: np.ndarray, period: float) -> np.ndarray:
    """Darkness in [0, 1] at the scale of a stroke, stretched to the photo's own range (2nd–98th percentile)."""
    dark = 1.0 - smooth_at_scale(gaussian, luma(rgb), period / 3)
    low, high = np.percentile(dark[::4, ::4], (2, 98))
    return np.clip((dark - low) / max(high - low, 1e-3), 0.0, 1.0)


class Hatch:
    """One layer of parallel strokes at ``angle`` (degrees, anticlockwise on screen), drawn strip by strip.

    The across-stroke coordinate u and the along-stroke coordinate v are linear in x and y. Smooth
    noise added to u makes the strokes waver; every stroke line gets its own pressure and is
    broken into dashes of its own length and offset, which taper off at both ends. The noise and
    the per-line tables are drawn here, once for the whole image.
    """

    def __init__(self, shape, angle: float, period: float, rng):
        theta = np.deg2rad(angle)
        self.sin, self.cos = np.float32(np.sin(theta)), np.float32(np.cos(theta))
        self.period = np.float32(period)
        self.x = np.arange(shape[1], dtype=np.float32)[None, :]
        self.u = 0.15 * value_noise(shape, 6 * period, rng)
        for rows in row_strips(*shape):
            self.u[rows] += (self.x * self.sin + self.y(rows) * self.cos) / self.period
        self.lowest = int(np.floor(self.u.min()))
        lines = int(np.floor(self.u.max())) - self.lowest + 1
        self.tables = rng.random((3, lines), dtype=np.float32)  # pressure, dash length, offset per line

    @staticmethod
    def y(rows: slice) -> np.ndarray:
        return np.arange(rows.start, rows.stop, dtype=np.float32)[:, None]

    def coverage(self, rows: slice, strength: np.ndarray) -> np.ndarray:
        """Coverage in [0, 1] of the strokes on ``rows``; ``strength`` widens them from a fine line to most of the period."""
        u, period = self.u[rows], self.period
        line = np.floor(u)
        distance = np.abs(u - line - 0.5) * period  # px from the stroke's centre line
        stroke = np.clip(period * (0.1 + 0.25 * strength) - distance + 0.5, 0.0, 1.0)
        index = (line - self.lowest).astype(np.intp)
        pressure, dash, offset = (table[index] for table in self.tables)
        along = (self.x * self.cos - self.y(rows) * self.sin) / (period * (6 + 10 * dash)) + offset
        taper = np.clip(np.minimum(along - np.floor(along), np.ceil(along) - along) * 8.0, 0.0, 1.0)
        return stroke * taper * (0.55 + 0.45 * pressure)
