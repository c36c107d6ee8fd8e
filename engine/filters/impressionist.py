"""Impressionist: the photo repainted in short dabs of broken colour that follow the forms, coarse to fine.

Hertzmann's layered painting (see :mod:`..marks.brush`) with his "impressionist" choices: short strokes
that turn freely with the edges, each stroke's value and saturation varied a little so that
neighbouring dabs of one colour do not merge, and a light relief. Finer brushes go only where the
canvas still misses the photo, so eyes and mouths are repainted in small dabs rather than lost
under large ones.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from ..marks.brush import Style, halving_radii, paint
from .registry import register


@register(
    "impressionist",
    label="Impressionist",
    help="Short dabs of broken colour that follow the forms, broad ones first and small ones where the detail is.",
    crops=True,
    params=[
        Param("brush", "float", 16.0, "radius of the largest brush", min=1.0, max=100.0, length=True, mark=True),
        Param("layers", "int", 4, "number of brush sizes, each half the one before", min=1, max=6),
        Param("stroke_length", "int", 4, "longest stroke, in steps of its brush radius", min=1, max=32),
        Param("detail", "float", 0.08, "colour error a finer brush repaints (lower = more small dabs)", min=0.01, max=0.5),
        Param("jitter", "float", 0.12, "how much each dab's value and saturation vary (broken colour)", min=0.0, max=0.5),
        Param("relief", "float", 0.6, "strength of the paint's body: lit relief, bristle streaks, dry brush (0 = flat paint)", min=0.0, max=2.0),
        seed_param("random seed of the dabs' order, colour variation and bristles"),
    ],
)
def impressionist(rgb, *, brush, layers, stroke_length, detail, jitter, relief, seed):
    """Hertzmann's layered painting in short, freely turning dabs of jittered colour: broken colour that follows the forms."""
    style = Style(
        radii=halving_radii(brush, layers), max_steps=stroke_length, min_steps=1, threshold=detail, curvature=1.0, spacing=1.5,
        jitter=jitter, bristles=5.0, streak=0.12, relief=relief,
    )
    return paint(rgb, style, np.random.default_rng(seed))
