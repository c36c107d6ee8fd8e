"""Watercolour: soft flat washes whose pigment pools at their edges and settles into the paper grain.

After Bousseau et al. 2006 ("Interactive watercolor rendering with temporal coherence and
abstraction"), written from the paper: the photo is abstracted into washes (an edge-preserving
smoothing and a median), lightened towards the paper because a wash is transparent, then its
pigment density ``d`` is varied by three textures and applied with the paper's darkening model
``C' = C − (C − C²)(d − 1)``: paper grain (granulation), low-frequency turbulence (uneven flow)
and edge darkening (pigment carried to the border of a wet region as it dries).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..runtime.compiled import compiled, in_bands
from ..params import Param, seed_param
from ..marks.common import at_scale, edge_preserving, gaussian, luma, magnitude, value_noise, wide_gaussian
from .registry import register


@register(
    "watercolor",
    label="Watercolour",
    help="Transparent flat washes with darkened edges, pigment granulation and paper grain.",
    params=[
        Param("wash", "float", 32.0, "size of the flat washes (smoothing extent)", min=1.0, max=400.0, length=True, mark=True),
        Param("merge", "float", 0.25, "colour difference merged into one wash", min=0.01, max=1.0),
        Param("granulation", "float", 1.2, "pigment settling into the paper grain", min=0.0, max=2.0),
        Param("grain", "float", 2.0, "size of the paper grain", min=0.5, max=32.0, length=True, mark=True),
        Param("turbulence", "float", 0.5, "uneven pigment flow inside a wash", min=0.0, max=2.0),
        Param("edge_darkening", "float", 2.5, "pigment pooled along the edges of washes", min=0.0, max=4.0),
        Param("transparency", "float", 0.25, "how much the white paper lightens the light and middle washes", min=0.0, max=0.8),
        Param("detail", "float", 0.2, "fine detail painted with a small brush where the photo has it (0: broad washes only)",
              min=0.0, max=1.0),
        seed_param("random seed of the paper and flow textures"),
    ],
)
def watercolor(rgb, *, wash, merge, granulation, grain, turbulence, edge_darkening, transparency, detail, seed):
    """Bousseau's watercolour: abstracted washes lightened towards the paper, their pigment density varied by grain, flow and pooled edges."""
    washes = abstract(rgb, wash, merge)
    if detail > 0:
        washes = with_fine_detail(rgb, washes, detail, grain)
    washes = through_paper(washes, transparency)
    rng = np.random.default_rng(seed)
    excess = paper(rgb.shape[:2], grain, rng)  # pigment density d − 1; in place from here: no image-size temporaries
    excess *= granulation
    excess *= grain_showing(washes)
    excess += _scaled(flow(rgb.shape[:2], wash, rng), turbulence)
    excess += _scaled(wash_edges(washes, grain), edge_darkening)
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


def with_fine_detail(rgb, washes, detail, grain):
    """Where the broad washes lose what the photo holds (eyes, whiskers, lettering), a small brush's paint instead.

    The loss is the broad washes' local difference from the photo; ``detail`` sets how much loss
    calls for the small brush (at 1 a tenth of the range does, at 0.1 only the strongest).
    """
    loss = wide_gaussian(np.abs(luma(rgb) - luma(washes)), 2 * grain)
    return towards(washes, np.clip(loss * (10.0 * detail) ** 2 - 0.2, 0.0, 1.0), rgb)  # the small brush paints the photo itself


#: Washes darker than this luminance are not lightened by the paper: a dark is many glazes of pigment.
FULL_DARK = 0.5


def through_paper(washes: np.ndarray, transparency: float) -> np.ndarray:
    """The washes lightened by the white paper showing through, in the lights and middle tones only."""
    weight = np.minimum(luma(washes) * np.float32(transparency / FULL_DARK), np.float32(transparency))
    return towards(washes, weight, np.ones((1, 1, 3), np.float32))


def towards(washes: np.ndarray, weight: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``washes`` moved by ``weight`` (H×W) of the way to ``target`` (H×W×3, or a 1×1×3 colour), in place."""
    in_bands(_towards, 0, washes.shape[0], washes, weight, target, washes)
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


#: How much of the paper's grain still shows in the darkest wash (the lights show all of it).
DARK_GRAIN = 0.35


def grain_showing(washes: np.ndarray) -> np.ndarray:
    """How much the paper's grain shows through each wash, in [DARK_GRAIN, 1].

    A dark is many glazes of pigment that fill the paper's tooth, so it granulates less; without
    this the model's lightening, small in absolute terms, is large relative to a dark and the
    grain shows there as light speckle (a night sky, a dark backdrop), not as pigment.
    """
    showing = luma(washes)  # in place from here
    showing *= np.float32(1.0 / FULL_DARK)
    np.minimum(showing, 1.0, out=showing)
    showing *= np.float32(1.0 - DARK_GRAIN)
    showing += np.float32(DARK_GRAIN)
    return showing


def _scaled(plane: np.ndarray, factor: float) -> np.ndarray:
    """``factor`` × ``plane``, in place."""
    plane *= factor
    return plane


def paper(shape, grain: float, rng) -> np.ndarray:
    """Zero-mean paper relief: two octaves of fine value noise plus a touch of white noise."""
    relief = _octaves(value_noise(shape, grain, rng), value_noise(shape, 2.5 * grain, rng))  # in place from here
    relief += _scaled(gaussian(rng.random(shape, dtype=np.float32), 0.5), 0.5)  # the speckle
    relief /= 2.0
    relief -= 0.5
    return relief


def _octaves(coarse: np.ndarray, fine: np.ndarray) -> np.ndarray:
    """``coarse`` + 0.5 ``fine``, in place in ``coarse``."""
    coarse += _scaled(fine, 0.5)
    return coarse


def flow(shape, wash: float, rng) -> np.ndarray:
    """Zero-mean turbulence: low-frequency value noise at the scale of a few washes."""
    turbulence = _octaves(value_noise(shape, 4 * wash, rng), value_noise(shape, 1.5 * wash, rng))
    turbulence -= 0.75
    return turbulence


def wash_edges(washes: np.ndarray, grain: float) -> np.ndarray:
    """Edge darkening in [0, 1]: the gradient of the washes, normalised by its high percentile, on the dark side."""
    grey = luma(washes)
    factor = max(1.0, grain / 2.0)
    magnitude = at_scale(lambda small: blurred_gradient(small, grain / factor), grey, factor)
    scale = float(np.percentile(magnitude[::4, ::4], 99)) + 1e-4
    # pigment pools on the darker side of a border: where the pixel is darker than its neighbourhood
    darker = wide_gaussian(grey, 2 * grain)  # in place from here: clip((blur − grey)·40 + 0.5)
    darker -= grey
    del grey
    darker *= 40.0
    darker += 0.5
    np.clip(darker, 0.0, 1.0, out=darker)
    edges = np.divide(magnitude, scale, out=magnitude if magnitude.dtype == np.float32 else None)
    np.clip(edges, 0.0, 1.0, out=edges)
    edges *= darker
    return edges


def blurred_gradient(grey: np.ndarray, sigma: float) -> np.ndarray:
    """|∇| of ``grey`` blurred by ``sigma`` (a field that smooth is computed where ``sigma`` is 2 px)."""
    smooth = gaussian(grey, sigma)
    return magnitude(cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3))
