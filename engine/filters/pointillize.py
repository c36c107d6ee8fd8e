"""Pointillize: the photo as touching dots of divided colour, as Seurat and Signac painted.

Photoshop's Pointillize scatters dots of the image colour on a white ground, which lightens every dark and gives
each dot the one hue under it. A divisionist paints differently: the dots cover the canvas (only a little of a
toned ground peeks through), and a region's colour is split into neighbouring hues laid side by side, which mix in
the eye back to the colour seen (their optical mixture). So here:

* dots are laid in layers of jittered grids, ``cell`` apart, each ``dot_size`` × ``cell`` in radius, in a random
  order, over a ground that is the photo's own colour much blurred (lifted towards white by ``ground``);
* each dot takes the local colour (the photo blurred over about a dot) in CIELAB, its hue turned by one of
  −``division``, 0, +``division`` degrees, its chroma raised so the mean of the three keeps the local chroma, and
  its lightness jittered by a few L* with zero mean: the dots differ in hue, their mixture does not;
* where the colour is nearly grey a hue turn does nothing, so there the division alternates warm and cool, with a
  strength that fades to nothing towards black (no coloured specks in the shadows).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from ..marks.common import gaussian, planes, smooth_at_scale
from ..marks.dots import lay_dots
from .registry import register

#: Layers of dots; with the default dot size two layers leave a few per cent of ground between the dots.
LAYERS = 2

#: Spread of each dot's lightness (L*, standard deviation) and of its radius (fraction).
LIGHTNESS_JITTER = 4.0
RADIUS_JITTER = 0.15

#: Chroma (CIELAB) of the warm/cool division where the photo is grey, at full lightness, and the warm hue (degrees).
GREY_DIVISION_CHROMA = 8.0
WARM_HUE = 60.0


@register(
    "pointillize",
    label="Pointillize",
    help="Touching dots of divided colour, neighbouring hues side by side, as Seurat and Signac painted.",
    params=[
        Param("cell", "float", 9.0, "spacing of the dots", min=2.0, max=256.0, length=True, mark=True),
        Param("dot_size", "float", 0.6, "dot radius as a fraction of the spacing", min=0.2, max=1.5),
        Param("division", "float", 24.0, "hue turn (degrees) between a dot and its neighbours; 0: one hue", min=0.0, max=90.0),
        Param("ground", "float", 0.15, "ground under the dots: 0 the photo's own colour, 1 white", min=0.0, max=1.0),
        seed_param("random seed of the dot layout and colours"),
    ],
)
def pointillize(rgb: np.ndarray, *, cell: float, dot_size: float, division: float, ground: float, seed: int) -> np.ndarray:
    """Layers of jittered, overlapping dots over a toned ground, each dot's hue turned to a neighbour of the local one."""
    rng = np.random.default_rng(seed)
    shape = rgb.shape[:2]
    radius = max(0.7, dot_size * cell)
    ys, xs = np.concatenate([jittered_grid(shape, cell, rng) for _ in range(LAYERS)], axis=1)
    order = rng.permutation(ys.size)
    ys, xs = ys[order], xs[order]
    local = gaussian(rgb, 0.5 * radius)
    colours = divided_colours(local[np.minimum(ys.astype(np.int64), shape[0] - 1), np.minimum(xs.astype(np.int64), shape[1] - 1)],
                              division, rng)
    base = smooth_at_scale(gaussian, rgb, 2.0 * cell)  # a smooth field: blurred on a shrunk copy
    canvas = planes(base + np.float32(ground) * (1.0 - base))
    radii = radius * (1.0 + RADIUS_JITTER * rng.uniform(-1.0, 1.0, ys.size))
    lay_dots(canvas, ys, xs, radii, colours)
    return np.dstack(canvas)


def jittered_grid(shape: tuple[int, int], spacing: float, rng) -> np.ndarray:
    """2×N float positions (rows, columns): one uniform random point in every ``spacing``² square."""
    h, w = shape
    rows, cols = int(np.ceil(h / spacing)), int(np.ceil(w / spacing))
    ys = (np.arange(rows)[:, None] + rng.random((rows, cols))) * spacing
    xs = (np.arange(cols)[None, :] + rng.random((rows, cols))) * spacing
    return np.stack([np.minimum(ys, h - 0.5).ravel(), np.minimum(xs, w - 0.5).ravel()]).astype(np.float32)


def divided_colours(colours: np.ndarray, division: float, rng) -> np.ndarray:
    """N×3 sRGB: each colour with its hue turned by −``division``, 0 or +``division`` degrees (chosen at random, so the
    three are equally common), chroma compensated so the mean keeps it, lightness jittered with zero mean."""
    lab = cv2.cvtColor(colours[None].astype(np.float32), cv2.COLOR_RGB2Lab)[0]
    turn = np.deg2rad(division) * rng.integers(-1, 2, len(lab))
    gain = 3.0 / (1.0 + 2.0 * np.cos(np.deg2rad(division)))  # the mean of the three turned vectors is 1/gain of one
    a, b = lab[:, 1] * gain, lab[:, 2] * gain
    cos, sin = np.cos(turn), np.sin(turn)
    lightness = lab[:, 0]
    # Grey colours: warm and cool dots in turn, the pair's mean grey; none near black.
    chroma = np.hypot(lab[:, 1], lab[:, 2])
    grey_share = np.clip(1.0 - chroma / GREY_DIVISION_CHROMA, 0.0, 1.0) * np.clip(lightness / 50.0, 0.0, 1.0)
    warm = np.deg2rad(WARM_HUE)
    side = np.where(rng.random(len(lab)) < 0.5, 1.0, -1.0) * np.sign(division) * GREY_DIVISION_CHROMA * grey_share
    lab[:, 1] = a * cos - b * sin + side * np.cos(warm)
    lab[:, 2] = a * sin + b * cos + side * np.sin(warm)
    lab[:, 0] = np.clip(lightness + LIGHTNESS_JITTER * rng.standard_normal(len(lab)) * np.clip(lightness / 20.0, 0.0, 1.0), 0.0, 100.0)
    return np.clip(cv2.cvtColor(lab[None].astype(np.float32), cv2.COLOR_Lab2RGB)[0], 0.0, 1.0)
