"""Watercolour: flat transparent washes, pigment pooled at their wet edges, granulation in the paper's tooth, bare paper in the lights.

After Bousseau et al. 2006 ("Interactive watercolor rendering with temporal coherence and
abstraction") and Curtis et al. 1997 ("Computer-generated watercolor"), written from the papers:

* abstraction: the photo is flattened into washes (an edge-preserving smoothing and a median),
  and its value is laid down as a few glazes (a soft quantisation of the luma, the hue kept), so
  the photo's fine modelling does not survive: a cheek is two or three washes, not a gradient;
* the lights are left as bare paper, as a painter reserves them (the value above ``paper_white``),
  and the other washes are lightened by the paper showing through (a wash is transparent);
* the pigment density ``d`` of each wash is varied by three textures and applied with Bousseau's
  darkening model ``C' = C − (C − C²)(d − 1)``: granulation (pigment settling into the paper's
  tooth, at the paper's scale, never pixel speckle), low-frequency turbulence (uneven flow) and
  the wet edge (pigment carried to the border of a wet region as it dries: a thin dark rim on the
  inside of each wash, Curtis et al.'s edge darkening).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..runtime.compiled import compiled, in_bands
from ..params import Param, seed_param
from ..marks.common import edge_preserving, gaussian, luma, wide_gaussian
from .registry import register
from .watercolor_paper import flow, granulation_showing, paper_relief, wet_edges

#: The paper the washes are laid on: a slightly warm white.
PAPER = np.array([0.985, 0.975, 0.95], dtype=np.float32)


@register(
    "watercolor",
    label="Watercolour",
    help="Transparent flat washes with darkened wet edges, pigment granulation in the paper and bare paper in the lights.",
    params=[
        Param("wash", "float", 32.0, "size of the flat washes (smoothing extent)", min=1.0, max=400.0, length=True, mark=True),
        Param("merge", "float", 0.25, "colour difference merged into one wash", min=0.01, max=1.0),
        Param("glazes", "int", 6, "values the washes are laid in, light to dark (0: the smoothed value as it is)", min=0,
              max=16),
        Param("granulation", "float", 1.1, "pigment settling into the paper grain", min=0.0, max=2.0),
        Param("grain", "float", 2.0, "size of the paper grain", min=0.5, max=32.0, length=True, mark=True),
        Param("turbulence", "float", 0.5, "uneven pigment flow inside a wash", min=0.0, max=2.0),
        Param("edge_darkening", "float", 1.0, "pigment pooled along the wet edges of washes", min=0.0, max=4.0),
        Param("transparency", "float", 0.25, "how much the white paper lightens the light and middle washes", min=0.0, max=0.8),
        Param("paper_white", "float", 0.88, "wash value left as bare paper (1: none)", min=0.3, max=1.0),
        Param("detail", "float", 0.2, "fine detail painted with a small brush where the photo has it (0: broad washes only)",
              min=0.0, max=1.0),
        seed_param("random seed of the paper and flow textures"),
    ],
)
def watercolor(rgb, *, wash, merge, glazes, granulation, grain, turbulence, edge_darkening, transparency, paper_white,
               detail, seed):
    """Washes laid in glazes, lights left as paper, their pigment density varied by grain, flow and wet edges."""
    washes = abstract(rgb, wash, merge)
    edges = wet_edges(washes, grain)  # at the washes' own borders, not at the glazes' soft steps across a graded sky
    if glazes > 0:
        washes = in_glazes(washes, glazes, wash)
    if detail > 0:
        washes = with_fine_detail(rgb, washes, detail, grain)
    washes = through_paper(washes, transparency, paper_white)
    rng = np.random.default_rng(seed)
    excess = paper_relief(rgb.shape[:2], grain, rng)  # pigment density d − 1; in place from here
    excess *= granulation
    excess += _scaled(flow(rgb.shape[:2], wash, rng), turbulence)
    excess *= granulation_showing(washes)  # a dark, many glazes deep, shows less of either
    excess += _scaled(edges, edge_darkening)
    del edges
    np.clip(excess, -1.0, 1.0, out=excess)  # d in [0, 2], where the model holds: C' from 2C − C² to C², never below
    in_bands(_darken, 0, washes.shape[0], washes, excess, washes)
    return washes


@compiled
def _darken(washes, excess, out, first, last):
    """Bousseau's C' = C − (C − C²)(d − 1), as C (1 − e) + e C² with e = d − 1, rows first..last−1 (in float32,
    pixel by pixel: ``out`` may be ``washes``)."""
    one = np.float32(1.0)
    for y in range(first, last):
        for x in range(washes.shape[1]):
            e = excess[y, x]
            for c in range(3):
                colour = washes[y, x, c]
                out[y, x, c] = colour * (one - e) + e * (colour * colour)


def abstract(rgb: np.ndarray, wash: float, merge: float) -> np.ndarray:
    """Flat washes: domain-transform smoothing, then a median to round off what is left of fine detail."""
    flat = edge_preserving(rgb, wash, merge)
    if min(rgb.shape[:2]) < 5:
        return flat
    # in 8 bits: 4× faster than on floats, and a flat wash loses nothing to the quantisation (the grain goes on after)
    eight_bit = cv2.convertScaleAbs(flat, alpha=255.0)
    del flat  # before the median: the float washes are made again from the 8 bits
    washes = cv2.medianBlur(eight_bit, 5).astype(np.float32)
    washes *= np.float32(1 / 255)
    return washes


#: How much of a glaze's step in value is a soft ramp (the rest of the band is flat): 0 hard steps, 1 the value as it is.
GLAZE_SOFTNESS = 0.5


def in_glazes(washes: np.ndarray, glazes: int, wash: float) -> np.ndarray:
    """The washes' value laid in ``glazes`` flat steps, the hue kept (in place).

    A painter builds value from a few transparent layers, each flat, so the photo's fine modelling
    becomes a few steps with edges between them (which the wet edges then mark). The value is
    first smoothed a little further over a wash's width, so the steps' borders are smooth curves,
    not the tracing of every speck; each step ends in a short ramp (:data:`GLAZE_SOFTNESS`). Only
    modelling is stepped (:func:`modelled`): a sky's slow gradient is one graded wash, not rings.
    """
    grey = luma(washes)
    model = modelled(grey, wash)  # first: fewer planes are alive beside its own
    value = gaussian(grey, max(1.0, wash / 32.0))
    for top in range(0, washes.shape[0], GLAZE_ROWS):
        rows = slice(top, top + GLAZE_ROWS)
        _glaze_rows(washes[rows], grey[rows], value[rows], model[rows], glazes)
    return np.clip(washes, 0.0, 1.0, out=washes)


#: Rows of :func:`in_glazes`' staircase worked out at once: its temporaries stay a strip's size, not the image's.
GLAZE_ROWS = 256


def _glaze_rows(washes, grey, value, model, glazes: int) -> None:
    """A strip of :func:`in_glazes`: the soft staircase of the smoothed ``value`` (overwritten), towards the photo's
    ``grey`` where it is not ``model``-led, as a gain on ``washes`` (in place)."""
    value *= glazes
    base = np.floor(value)
    value -= base
    ramp = value - (1.0 - GLAZE_SOFTNESS)
    ramp /= GLAZE_SOFTNESS
    np.clip(ramp, 0.0, 1.0, out=ramp)
    stepped = ramp * ramp
    ramp *= 2.0
    stepped *= np.subtract(3.0, ramp, out=ramp)
    stepped += base + 0.5 * (1.0 - GLAZE_SOFTNESS)  # each step at its band's mean value: no lighter or darker overall
    np.copyto(stepped, value, where=base < 1)  # the darkest glaze as it is: a dark keeps its depth and hue
    stepped /= glazes
    stepped -= grey
    stepped *= model  # a graded sky stays one graded wash
    stepped += grey
    stepped /= np.maximum(grey, 1e-3)
    washes *= stepped[..., None]


#: The change of value across a wash's width below which a gradient is a graded wash (a sky), not modelling to lay
#: in glazes (a cheek, a ball: several times more); the glazes fade in over as much again.
GRADED_CHANGE = 0.03


def modelled(grey: np.ndarray, wash: float) -> np.ndarray:
    """How much of each place is modelling to lay in glazes, in [0, 1], from the value's change across a wash's width."""
    smooth = wide_gaussian(grey, wash / 4.0)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=1)  # central differences: twice the slope per px
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=1)
    del smooth
    np.multiply(gx, gx, out=gx)  # in place from here
    gx += np.multiply(gy, gy, out=gy)
    change = np.sqrt(gx, out=gx)
    change *= np.float32(0.5 * wash / GRADED_CHANGE)
    change -= 1.0
    return np.clip(change, 0.0, 1.0, out=change)


def with_fine_detail(rgb, washes, detail, grain):
    """Where the broad washes lose what the photo holds (eyes, whiskers, lettering), a small brush's paint instead.

    The loss is the broad washes' local difference from the photo; ``detail`` sets how much loss
    calls for the small brush (at 1 a tenth of the range does, at 0.1 only the strongest).
    """
    loss = luma(rgb)  # in place from here
    loss -= luma(washes)
    loss = wide_gaussian(np.abs(loss, out=loss), 2 * grain)
    loss *= (10.0 * detail) ** 2
    loss -= 0.2
    return towards(washes, np.clip(loss, 0.0, 1.0, out=loss), rgb)  # the small brush paints the photo itself


#: Washes darker than the first luminance are not lightened by the paper (a dark is many glazes of pigment), washes
#: lighter than the second are lightened fully.
UNLIT, FULLY_LIT = 0.3, 0.6
#: Over how much value below ``paper_white`` a wash fades into bare paper.
PAPER_RAMP = 0.12


def through_paper(washes: np.ndarray, transparency: float, paper_white: float) -> np.ndarray:
    """The washes lightened by the paper showing through in the lights and middle tones, and bare paper where every
    channel is lighter than ``paper_white`` (the whites a painter leaves unpainted; a light orange is still a wash)."""
    weight = luma(washes)  # in place from here
    weight -= UNLIT
    weight *= np.float32(1.0 / (FULLY_LIT - UNLIT))
    np.clip(weight, 0.0, 1.0, out=weight)
    weight *= np.float32(transparency)
    reserved = washes.min(axis=2)
    reserved -= paper_white - PAPER_RAMP
    reserved /= PAPER_RAMP
    np.clip(reserved, 0.0, 1.0, out=reserved)
    np.maximum(weight, reserved, out=weight)
    return towards(washes, weight, PAPER.reshape(1, 1, 3))


def towards(washes: np.ndarray, weight: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``washes`` moved by ``weight`` (H×W) of the way to ``target`` (H×W×3, or a 1×1×3 colour), in place."""
    in_bands(_towards, 0, washes.shape[0], washes, np.ascontiguousarray(weight, dtype=np.float32), target, washes)
    return washes


@compiled
def _towards(washes, weight, target, out, first, last):
    """Rows first..last−1 of washes + weight · (target − washes), in float32 (``out`` may be ``washes``)."""
    for y in range(first, last):
        ty = y if target.shape[0] > 1 else 0
        for x in range(washes.shape[1]):
            tx = x if target.shape[1] > 1 else 0
            for c in range(3):
                colour = washes[y, x, c]
                out[y, x, c] = colour + weight[y, x] * (target[ty, tx, c] - colour)


def _scaled(plane: np.ndarray, factor: float) -> np.ndarray:
    """``factor`` × ``plane``, in place."""
    plane *= factor
    return plane
