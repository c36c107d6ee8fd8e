"""Pencil drawing shared by coloured pencil and pencil sketch: hatching by tone along the form, contours, paper tooth.

After Lu, Xu and Jia ("Combining sketch and tone for pencil drawing production", 2012): a drawing
is a stroke layer (contours drawn along the edges, a little past their ends) times a tone layer
(pencil texture laid down until the paper is as dark as the photo). Here the tone layer is made
of separate strokes, as an illustrator hatches:

* the photo's value sets how much of the paper the pencil must cover (light areas stay paper, a
  navy jacket or a night sky is covered almost wholly), shared out among the layers of hatching
  its tone band has (:data:`LAYER_TONES`: one along the form in light tones, a second and third
  direction only in mid and dark ones), so darker tones are cross-hatched and light ones are not;
* each layer scatters stroke centres with a density set by the tone (the coverage of randomly
  placed strokes is 1 − exp(−density × stroke area)), a random pressure and a small turn each,
  and draws each along its streamline of the edge tangent flow (Kang et al.), turned by the
  layer's angle: a stroke follows the form (a little stiffer than the streamline, as a hand
  is), tapers and fades towards both ends, and is as dark as its pressure;
* a stroke fades, pixel by pixel, where the photo itself is lighter than its layer's tone, so
  hatching stops at the edges of shadows and light detail stays visible through it; what the
  strokes leave too light is filled with graphite rubbed into the paper's tooth (Lu et al.'s tone
  layer), and every mark is modulated by a fine paper grain;
* the direction is the flow where the form gives one and the hand's slant where it does not, and
  flat mid-tones are one layer of even, parallel strokes (:mod:`.hatching_flow`).

Strokes are drawn at full resolution as anti-aliased tapered stamps along their streamline; the
fields they follow (the flow, the contours' edge strength) are found at a reduced resolution, so
the cost per pixel stays about that of a 1-MP drawing at any size.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import cv2
import numpy as np

from ..params import Param, seed_param
from ..runtime.compiled import compiled, in_bands
from .common import LUMA, enlarge, luma, shrink
from .flow import Flow, draw_strokes
from .hatching_contours import drawn_contours
from .hatching_flow import hatching_flow
from .hatching_tone import (LAYER_TONES, STRIP_ROWS, TONE_RAMP, cover_of, hatch_shares, layer_density, spill_limit,
                            tone_darkness, wide_gaussian_into)
from .pencil_paper import paper_tooth, skip_paper_tooth

#: The hatching's flow is found on the photo shrunk until a stroke is this many px wide (the
#: strokes themselves are drawn at full resolution).
WORK_WIDTH = 2.0
#: Each hatch layer's direction relative to the flow, degrees (the first along the form).
LAYER_TURNS = (0.0, 90.0, 45.0)
#: The share of a ``width`` × ``length`` box a stroke darkens, weighted by its darkness (its taper and fade).
STROKE_FILL = 0.76
#: Strokes are between 1 − this and 1 times the declared length, at random.
LENGTH_SPREAD = 0.4
#: How much of its direction a stroke keeps from step to step (0: a streamline of the flow).
STIFFNESS = 0.6
#: How much of the paper's tooth rubbed graphite skips, relative to a stroke (a stump pushes it
#: into the valleys a stroke rides over).
RUBBED_TOOTH = 0.4


def hatching_params(own: list[Param], *, stroke_width: float, layers: int, flow_scale: float, jitter: float, smudge: float,
                    white: float, outline: float, grain: float, stroke_length: float = 34.0, pressure: float = 0.6,
                    outline_width: float = 1.2) -> list[Param]:
    """The parameters every hatched medium shares, with that medium's defaults, and its ``own`` among them (after the
    contours, before the grain)."""
    return [
        Param("stroke_width", "float", stroke_width, "width of a pencil stroke", min=0.5, max=32.0, length=True, mark=True),
        Param("stroke_length", "float", stroke_length, "length of a hatch stroke", min=3.0, max=400.0, length=True, mark=True),
        Param("layers", "int", layers, "most hatch layers, each at a new angle to the form, in the darkest tones", min=1,
              max=len(LAYER_TURNS)),
        Param("flow_scale", "float", flow_scale, "how broadly the hatching direction is averaged over the form", min=1.0,
              max=200.0, length=True, mark=True),
        Param("jitter", "float", jitter, "how far a stroke's direction wanders from the form, degrees", min=0.0, max=45.0),
        Param("pressure", "float", pressure, "how much the pressure varies from stroke to stroke (0: all alike)", min=0.0,
              max=1.0),
        Param("smudge", "float", smudge, "how much of the tone is graphite rubbed into the paper instead of strokes",
              min=0.0, max=1.0),
        Param("white", "float", white, "the photo's luma left as bare paper; darker values are stretched below it", min=0.3,
              max=1.0),
        Param("outline", "float", outline, "strength of the contours", min=0.0, max=1.0),
        Param("outline_width", "float", outline_width, "width of the contours", min=0.5, max=32.0, length=True, mark=True),
        *own,
        Param("grain", "float", grain, "how much of a stroke the paper's tooth breaks up", min=0.0, max=1.0),
        seed_param("random seed of the strokes, their pressure and the paper's tooth"),
    ]


@dataclass(frozen=True)
class Strokes:
    """How the pencil is held, in px of the full image: stroke width and length, how much pressure and
    direction vary from stroke to stroke (``jitter`` in degrees), how broadly the flow is averaged,
    how many hatch layers at most, and how much of the tone is left to graphite rubbed into the
    paper (``smudge``; the strokes lay down the rest)."""

    width: float
    length: float
    pressure: float
    jitter: float
    flow_scale: float
    layers: int
    smudge: float


def draw(
    rgb: np.ndarray,
    pencil: np.ndarray,
    outline_colour: np.ndarray,
    strokes: Strokes,
    *,
    white: float,
    knee: float = 0.0,
    outline: float,
    outline_width: float,
    grain: float,
    paper: np.ndarray,
    rng: np.random.Generator,
    outline_depth: float = 1.0,
    blended_layers: int = 0,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """The drawing of ``rgb`` on ``paper`` with pencils of colour ``pencil`` (H×W×3, or a colour).

    ``white`` is the photo's luma drawn as bare paper; the values between ``knee`` and it are
    stretched to reach it, darker ones kept (:func:`.hatching_tone.drawn_value`). The paper is covered until the drawing's luma is the
    photo's (subtractive: a mark of pencil colour C and strength m keeps 1 − m(1 − C) of the light).
    The contours are drawn in ``outline_depth`` × ``outline_colour`` (a darker pencil of the same
    image without another copy of it); the first ``blended_layers`` hatch layers blend where they
    cross (see _lay_down). The drawing goes into ``out`` if given (an H×W×3 float32
    array, which may be ``pencil``: each pixel's pencil is read before the drawing overwrites it).
    Each full-size field is let go as soon as it is used, and the per-pixel planes read once are made a strip at a time:
    the tone planes go before the last hatch layer is drawn, the strokes' second canvas holds the photo's luma, the
    spill limit, the light the hatching keeps and the rubbed tone in turn, and the cover and the paper's tooth are
    folded into the rubbed tone and the contours before the last pass, so at its peak the drawing holds about nine planes of
    the image's size: its marks, the pencils (the output) and two more.
    """
    shape = rgb.shape[:2]
    grey = luma(rgb)
    pencil, outline_colour = colour_plane(pencil), colour_plane(outline_colour)
    darkness = tone_darkness(grey, strokes.width, white, knee)
    tones = np.asarray(LAYER_TONES[: strokes.layers], dtype=np.float32)

    factor = max(1.0, strokes.width / WORK_WIDTH)  # the flow is found where a stroke is WORK_WIDTH px wide
    flow, form = hatching_flow(shrink(grey, factor), max(1.0, strokes.flow_scale / factor))
    flow = Flow(flow.tx, flow.ty, coherence=None)  # the strokes read only its direction
    flat_share = enlarge(1.0 - form, shape)  # where the form is flat, the cross-hatching's share goes to the first layer
    del form
    del grey  # made again for the contours: not alive beside the strokes
    tooth_stream = copy.deepcopy(rng)  # the paper's tooth comes here in the random stream, but is made after the strokes
    skip_paper_tooth(shape, strokes.width, rng)
    marks = np.empty((strokes.layers + 1, *shape), dtype=np.float32)  # the hatch layers, then the strokes' second canvas
    for i in range(len(tones)):
        density = functools.partial(_density_rows, darkness=darkness, tones=tones, layer=i, flat=flat_share, pencil=pencil,
                                    smudge=strokes.smudge)
        centres = scattered_centres(density, stroke_area(strokes), rng, shape[0])  # the density made a strip at a time
        del density
        if i == len(tones) - 1:  # the tone planes are let go before the last layer is drawn (the darkness made again)
            del flat_share, darkness
        hatch_layer(centres, flow, i, strokes, rng, out=marks[i], spare=marks[-1])
        del centres
    del flow
    contours = drawn_contours(luma(rgb), outline, outline_width, rng)  # at their own resolution, the strokes' planes free
    tooth = paper_tooth(shape, strokes.width, grain, tooth_stream)
    bare = marks[-1]  # the strokes' second canvas holds the photo's luma, the spill limit, then the light they keep
    cv2.transform(rgb, LUMA[None, :], dst=bare[..., None])
    darkness = tone_darkness(bare, strokes.width, white, knee)
    spill_limit(darkness, strokes.length, out=bare)
    cover = cover_of(darkness, pencil, out=darkness)
    del darkness
    for top in range(0, shape[0], STRIP_ROWS):  # the photo's luma made again a strip at a time
        last = min(top + STRIP_ROWS, shape[0])
        in_bands(_fade_layers, top, last, marks, luma(rgb[top:last]), np.int64(top), np.float32(max(white, 1e-3)),
                 np.float32(min(knee, white - 1e-3)), tooth, bare, tones, np.float32(TONE_RAMP), bare)
    rubbed = wide_gaussian_into(bare, strokes.length / 4, out=bare)  # then the hatching's cover, seen from a step back
    del bare
    rubbed = np.subtract(1.0, rubbed, out=rubbed)
    in_bands(_rub, 0, shape[0], cover, tooth, rubbed)  # then the graphite rubbed in
    del cover
    lines = np.zeros(shape, dtype=np.float32)
    if contours is not None:  # enlarged into their plane: no image-size copy beside it
        cv2.resize(contours, shape[::-1], dst=lines, interpolation=cv2.INTER_LINEAR)
    del contours
    np.clip(lines, 0.0, 1.0, out=lines)
    lines *= tooth  # the contours as the paper's tooth catches them
    del tooth
    out = np.empty_like(rgb) if out is None else out
    in_bands(
        _lay_down, 0, shape[0], marks[:-1], rubbed, lines, pencil, outline_colour, np.float32(outline_depth),
        np.ascontiguousarray(paper, dtype=np.float32), np.int64(blended_layers), out,
    )
    return out


def _density_rows(rows: slice, *, darkness, tones, layer: int, flat, pencil, smudge: float) -> np.ndarray:
    """The optical density of hatch ``layer`` (:func:`.hatching_tone.layer_density` times its share of the tone,
    :func:`.hatching_tone.hatch_shares`) in ``rows``: no image-size plane of the shares."""
    dark = darkness[rows]
    strip = layer_density(dark, tones, layer, flat[rows])
    strip *= hatch_shares(dark, cover_of(dark, pencil[rows] if pencil.shape[0] > 1 else pencil), tones, smudge)
    return strip


def colour_plane(colour: np.ndarray) -> np.ndarray:
    """An H×W×3 colour image as it is, a single colour as a 1×1×3 image (the kernels read either)."""
    return np.ascontiguousarray(colour if colour.ndim == 3 else colour.reshape(1, 1, 3), dtype=np.float32)


@compiled
def _fade_layers(marks, grey, top, white, knee, tooth, spill, tones, ramp, bare, first, last):
    """Each hatch layer's marks caught by the paper's tooth, thinned where they spill past their region (``spill``,
    see :func:`.hatching_tone.spill_limit`) and faded where the photo's own darkness (its drawn value, unblurred) is
    below the layer's tone (hatching stops at a shadow's edge, light detail shows through); ``bare`` the light they
    keep together. ``grey`` holds the photo's luma from row ``top`` on."""
    w = bare.shape[1]
    for y in range(first, last):
        for x in range(w):
            g = grey[y - top, x]
            value = g if g <= knee else knee + (g - knee) * (np.float32(1.0) - knee) / (white - knee)
            darkness = np.float32(1.0) - min(max(value, np.float32(0.0)), np.float32(1.0))
            kept = 1.0
            for i in range(tones.shape[0]):
                fade = min(1.0, max(0.0, (darkness - tones[i]) / ramp))
                mark = marks[i, y, x] * tooth[y, x] * spill[y, x] * fade
                marks[i, y, x] = mark
                kept *= 1.0 - mark
            bare[y, x] = kept


@compiled
def _rub(cover, tooth, seen, first, last):
    """Lu et al.'s tone layer in place of ``seen`` (the hatching's cover seen from a step back): graphite rubbed in
    where the hatching leaves the paper lighter than the photo's ``cover`` wants, less where the paper's tooth skips
    it (see :data:`RUBBED_TOOTH`)."""
    for y in range(first, last):
        for x in range(seen.shape[1]):
            rubbed = min(1.0, max(0.0, (cover[y, x] - seen[y, x]) / max(1.0 - seen[y, x], 0.05)))
            seen[y, x] = rubbed * (1.0 - RUBBED_TOOTH * (1.0 - tooth[y, x]))


@compiled
def _lay_down(marks, rubbed, lines, pencil, contour, depth, paper, blended, out, first, last):
    """The paper, with the hatch layers ``marks``, the ``rubbed`` tone (:func:`_rub`) and the ``lines`` of the contours
    on top (in ``depth`` × ``contour``). The rubbed tone and the first ``blended`` layers are one pencil: where its
    strokes cross, the paper they cover together (1 − Π(1 − m)) takes its colour C, keeping 1 − m(1 − C) of the light, so
    crossings are as dark as the pencil, not near black (a wax pencil); each later layer glazes over them (graphite
    burnishes darker where it crosses)."""
    layers = marks.shape[0]
    w = out.shape[1]
    for y in range(first, last):
        py = y if pencil.shape[0] > 1 else 0
        cy = y if contour.shape[0] > 1 else 0
        for x in range(w):
            px = x if pencil.shape[1] > 1 else 0
            cx = x if contour.shape[1] > 1 else 0
            line = lines[y, x]
            bare = 1.0 - rubbed[y, x]
            for i in range(blended):
                bare *= 1.0 - marks[i, y, x]
            for c in range(3):
                absorbed = 1.0 - pencil[py, px, c]
                light = paper[c] * (1.0 - (1.0 - bare) * absorbed) * (1.0 - line * (1.0 - depth * contour[cy, cx, c]))
                for i in range(blended, layers):
                    light *= 1.0 - marks[i, y, x] * absorbed
                out[y, x, c] = light


def stroke_area(strokes: Strokes) -> float:
    """The optical density one stroke lays down over one pixel, summed over the pixels it darkens."""
    return STROKE_FILL * (1.0 - 0.5 * strokes.pressure) * strokes.width * strokes.length * (1.0 - 0.5 * LENGTH_SPREAD)


def hatch_layer(centres: tuple[np.ndarray, np.ndarray], flow: Flow, index: int, strokes: Strokes, rng, out: np.ndarray,
                spare: np.ndarray) -> None:
    """Coverage of hatch layer ``index`` into ``out``: its strokes drawn along the flow turned by the layer's angle.

    The layer's stroke centres (rows, columns) are scattered with the Poisson density that gives it its optical
    density (:func:`scattered_centres` with :func:`stroke_area`), each stroke with its own pressure, length (see
    :data:`LENGTH_SPREAD`) and a direction off the layer's by up to ``jitter`` degrees. ``spare`` is a plane of
    ``out``'s size the drawing may use as its second canvas.
    """
    ys, xs = centres
    count = len(ys)
    ys = ys + rng.random(count, dtype=np.float32) - 0.5  # anywhere in their pixel, not on a grid
    xs = xs + rng.random(count, dtype=np.float32) - 0.5
    jitter = np.deg2rad(strokes.jitter) * (2.0 * rng.random(count, dtype=np.float32) - 1.0)
    pressure = 1.0 - strokes.pressure * rng.random(count, dtype=np.float32)
    length = strokes.length * (1.0 - LENGTH_SPREAD * rng.random(count, dtype=np.float32))
    order = rng.permutation(count)  # strokes in random order: the two halves drawn at once cover alike
    draw_strokes(
        ys[order], xs[order], pressure[order], (np.deg2rad(LAYER_TURNS[index]) + jitter)[order], length[order],
        flow, strokes.width, STIFFNESS, out, spare=spare,
    )


#: Rows of random numbers drawn at once when stroke centres are scattered (the same stream as one draw
#: over the whole image, without a full-size plane of it).
SCATTER_ROWS = 256


def scattered_centres(share, area: float, rng, height: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the pixels that start a stroke: each with probability ``share`` / ``area``.

    ``share`` is an H×W plane, or a function giving the plane's rows of a slice, ``height`` rows in all: the share is
    then only ever made :data:`SCATTER_ROWS` rows at a time.
    """
    share_of = share if callable(share) else share.__getitem__
    rows, cols = [], []
    for top in range(0, share.shape[0] if height is None else height, SCATTER_ROWS):
        band = share_of(slice(top, top + SCATTER_ROWS))
        ys, xs = np.nonzero(rng.random(band.shape, dtype=np.float32) < band / area)
        rows.append(ys + top)
        cols.append(xs)
    return np.concatenate(rows), np.concatenate(cols)
