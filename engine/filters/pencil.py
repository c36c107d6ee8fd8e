"""Coloured pencil: layered hatching in the photo's own colours, along the form, on toothed paper.

Strokes follow the edge tangent flow (Kang et al.) and tone comes from the photo's value (Lu, Xu
and Jia): light areas are bare paper, each darker band of tone adds a layer of strokes at a new
angle to the form, dark areas are covered almost wholly, so a navy jacket stays navy. Every stroke
is tapered, has its own pressure, length and a slight turn, and catches only the paper's tooth; its
colour is the photo's local colour as a saturated pencil a little darker than the photo, so the
layers build up the photo's hue and value together. Contours are drawn in a darker pencil of the
same hue. The method is in :mod:`..marks.hatching`.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..runtime.compiled import at_once, compiled, in_bands
from ..marks.common import gaussian, luma, smooth_at_scale
from ..marks.hatching import Strokes, draw, hatching_params
from ..marks.hatching_tone import drawn_value
from .registry import register

#: Slightly warm drawing paper.
PAPER = np.array([0.98, 0.97, 0.94], dtype=np.float32)
#: Most of the paper a pencil of the photo's own hue should have to cover to reach its value (the
#: rest of the paper shows between strokes); darker values take a darker pencil.
USUAL_COVER = 0.7
#: A pencil is between these fractions of the photo's local colour: in light tones a little lighter
#: than the photo (a light touch: they are drawn lighter than the photo, see ``white``), in dark
#: tones darker (pigment pressed in, not a wash).
LEAST_DEPTH, MOST_DEPTH = 0.65, 1.15
#: The lights over this much luma below ``white`` are stretched to bare paper; darker tones are drawn as they are
#: (the whole range stretched lightens every middle tone, and the drawing reads as a faded photo).
LIGHT_STRETCH = 0.2
#: Strokes are drawn as if they covered at least this much of the paper (their chroma boost's limit).
LEAST_COVER = 0.5
#: The contour pencil's colour is the hatching pencil's times this.
CONTOUR_DEPTH = 0.6


@register(
    "pencil",
    label="Coloured pencil",
    help="Coloured-pencil drawing: tapered strokes in the photo's colours that follow the form, cross-hatched where it is darker, on toothed paper.",
    crops=True,
    params=hatching_params(
        [Param("saturation", "float", 1.15, "colour saturation of the pencils", min=0.0, max=3.0)],
        stroke_width=2.4, layers=3, flow_scale=12.0, jitter=12.0, smudge=0.3, white=0.88, outline=0.5, grain=0.45,
    ),
)
def pencil(rgb, *, stroke_width, stroke_length, layers, flow_scale, jitter, pressure, smudge, white, outline, outline_width, saturation, grain, seed):
    """Coloured-pencil hatching along the form in pencils of the photo's own hues, layered as its tone darkens, on toothed paper."""
    strokes = Strokes(stroke_width, stroke_length, pressure, jitter, flow_scale, layers, smudge)
    pencil_colour = pencils(pencil_colours(rgb, stroke_width, saturation), white)
    return draw(
        rgb, pencil_colour, pencil_colour, strokes,
        white=white, knee=white - LIGHT_STRETCH, outline=outline, outline_width=outline_width, grain=grain, paper=PAPER,
        rng=np.random.default_rng(seed), outline_depth=CONTOUR_DEPTH, blended_layers=layers, out=pencil_colour,
    )


def pencil_colours(rgb: np.ndarray, stroke_width: float, saturation: float) -> np.ndarray:
    """The photo's local colour over a stroke's width (a window's colour is kept, not the wall's around it), its
    saturation scaled by ``saturation``."""

    def saturated(image, sigma):
        local = gaussian(image, sigma)
        in_bands(_saturate_rows, 0, local.shape[0], local, luma(local), np.float32(saturation))
        return local

    return smooth_at_scale(saturated, rgb, stroke_width)


#: Rows of the pencils made at once (their tone planes are a strip's, not the image's).
PENCIL_ROWS = 256


def pencils(colour: np.ndarray, white: float) -> np.ndarray:
    """The pencil that draws each place: the photo's hue, as dark and as vivid as its strokes must be.

    Its value is the one whose strokes reach the photo's value when they cover
    :data:`USUAL_COVER` of the paper: an orange suit is drawn densely in a bright orange, not
    sparsely in a brick red; only dark values take a darker pencil (and then cover more). Its
    chroma is the photo's divided by the share of paper its strokes cover, so that from a step
    back (strokes and the paper between them averaged) the drawing has the photo's colour.
    ``colour`` (a temporary of the caller's) becomes the pencils, in place, :data:`PENCIL_ROWS` rows at a time (two
    strips at once).
    """
    strips = [colour[top:top + PENCIL_ROWS] for top in range(0, colour.shape[0], PENCIL_ROWS)]
    for pair in range(0, len(strips), 2):
        first, second = strips[pair], strips[pair + 1:pair + 2]
        at_once(lambda: _pencils_in(first, white), lambda: [_pencils_in(strip, white) for strip in second])
    return colour


def _pencils_in(colour: np.ndarray, white: float) -> None:
    """:func:`pencils` of the rows ``colour`` holds, in place."""
    grey = luma(colour)
    value = np.maximum(drawn_value(grey, white, white - LIGHT_STRETCH), 1e-3)
    wanted = 1.0 - (1.0 - value) / USUAL_COVER  # the pencil's luma that gives the value at that cover
    depth = np.clip(wanted / np.maximum(grey, 1e-3), LEAST_DEPTH, MOST_DEPTH)
    cover = np.clip((1.0 - value) / np.maximum(1.0 - depth * grey, 0.05), LEAST_COVER, 1.0)
    _boost_rows(colour, grey, 1.0 / cover, depth * grey, 0, colour.shape[0])


@compiled
def _saturate_rows(local, grey, saturation, first, last):
    """Rows first..last−1 of ``local`` (H×W×3) in place: clip(grey + saturation · (local − grey), 0, 1)."""
    for y in range(first, last):
        for x in range(local.shape[1]):
            g = grey[y, x]
            for c in range(3):
                local[y, x, c] = min(max(g + saturation * (local[y, x, c] - g), np.float32(0.0)), np.float32(1.0))


@compiled
def _boost_rows(colour, grey, boost, base, first, last):
    """Rows first..last−1 of ``colour`` (H×W×3) in place: clip((colour − grey) · boost + base, 0, 1), the chroma boosted
    about the pencil's own luma ``base``."""
    for y in range(first, last):
        for x in range(colour.shape[1]):
            g, b, offset = grey[y, x], boost[y, x], base[y, x]
            for c in range(3):
                colour[y, x, c] = min(max((colour[y, x, c] - g) * b + offset, np.float32(0.0)), np.float32(1.0))
