"""Pencil sketch: graphite contours and hatching along the form, toned by the photo's value.

Lu, Xu and Jia's pencil drawing ("Combining sketch and tone for pencil drawing production"): a
stroke layer of contours drawn along the edges and a little past their ends, times a tone layer
that darkens the paper as much as the photo is dark, here built of tapered graphite strokes that
follow the edge tangent flow (Kang et al.), cross-hatched in the darks, with graphite rubbed into
the paper's tooth where strokes alone stay too light. ``colour`` lays the photo's colour under the
graphite (Lu et al.'s colour pencil drawing: the sketch as the value, the photo's chroma kept).
The method is in :mod:`..marks.hatching`.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..marks.common import gaussian, luma, smooth_at_scale
from ..marks.hatching import Strokes, draw, hatching_params
from .registry import register

#: Sketching paper, a touch cooler than the coloured pencil's.
PAPER = np.array([0.96, 0.96, 0.94], dtype=np.float32)
#: Graphite: a dark, slightly blue grey.
GRAPHITE = np.array([0.22, 0.22, 0.25], dtype=np.float32)


@register(
    "pencil_sketch",
    label="Pencil sketch",
    help="Graphite pencil sketch: contours and hatching that follow the form, as dark as the photo, on toothed paper.",
    crops=True,
    params=hatching_params(
        [Param("colour", "float", 0.0, "how much of the photo's colour shows under the graphite (0: graphite only)", min=0.0, max=1.0)],
        stroke_width=1.4, layers=2, flow_scale=10.0, jitter=8.0, smudge=0.35, white=0.8, outline=0.65, grain=0.5,
    ),
)
def pencil_sketch(rgb, *, stroke_width, stroke_length, layers, flow_scale, jitter, pressure, smudge, white, outline, outline_width,
                  colour, grain, seed):
    """Graphite contours and hatching along the form, as dark as the photo, on toothed paper; ``colour`` lays the photo's chroma under it."""
    strokes = Strokes(stroke_width, stroke_length, pressure, jitter, flow_scale, layers, smudge)
    sketch = draw(
        rgb, GRAPHITE, GRAPHITE, strokes,
        white=white, outline=outline, outline_width=outline_width, grain=grain, paper=PAPER,
        rng=np.random.default_rng(seed),
    )
    if colour <= 0:
        return sketch
    return tinted(sketch, rgb, colour, stroke_width)


def tinted(sketch: np.ndarray, rgb: np.ndarray, amount: float, stroke_width: float) -> np.ndarray:
    """The sketch's value with ``amount`` of the photo's local chroma (Lu et al.'s colour pencil drawing)."""
    local = smooth_at_scale(gaussian, rgb, 2.0 * stroke_width)
    chroma = local - luma(local)[..., None]
    return sketch + np.float32(amount) * chroma
