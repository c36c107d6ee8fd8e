"""Oil paint: the photo repainted in curved, thick brush strokes of several sizes, coarse to fine, lit for their relief.

Hertzmann's layered painting (see :mod:`..marks.brush`): broad strokes first, then ever smaller ones
only where the canvas still misses the photo's detail; strokes follow the form and end in a
dry-brush tail; their bristle-ridged paint is lit from the top left.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from ..marks.brush import Style, halving_radii, paint
from .registry import register


@register(
    "oil",
    label="Oil paint",
    help="Thick curved brush strokes that follow the forms, broad ones first and finer ones where the detail is, lit for their relief.",
    crops=True,
    params=[
        Param("brush", "float", 14.0, "radius of the largest brush", min=1.0, max=100.0, length=True, mark=True),
        Param("layers", "int", 4, "number of brush sizes, each half the one before", min=1, max=6),
        Param("stroke_length", "int", 8, "longest stroke, in steps of its brush radius", min=1, max=32),
        Param("detail", "float", 0.08, "colour error a finer brush repaints (lower = more fine strokes)", min=0.01, max=0.5),
        Param("relief", "float", 0.6, "strength of the paint's body: lit relief, bristle streaks, dry brush (0 = flat paint)", min=0.0, max=2.0),
        seed_param("random seed of the stroke order and bristles"),
    ],
)
def oil_paint(rgb: np.ndarray, *, brush: float, layers: int, stroke_length: int, detail: float, relief: float, seed: int) -> np.ndarray:
    """Hertzmann's layered painting in long curved strokes, broad to fine, with the lit relief of thick paint."""
    style = Style(
        radii=halving_radii(brush, layers), max_steps=stroke_length, min_steps=2, threshold=detail, curvature=0.8,
        spacing=2.0, relief=relief,
    )
    return paint(rgb, style, np.random.default_rng(seed))
