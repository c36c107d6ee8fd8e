"""How the drawing's tone is shared among the hatch layers and the graphite rubbed into the paper.

The photo's luma becomes the drawing's value (:func:`drawn_value`), its darkness (1 − the value)
decides which hatch layers a place has (:data:`LAYER_TONES`) and how much of the paper each must
cover (:func:`hatch_shares`); where the form is flat the mid-tones' crossing layer gives its share
to the first, so a plain wall is one layer of even strokes (:func:`layer_density`).
"""

from __future__ import annotations

import cv2
import numpy as np

from .common import gaussian, luma

#: The darkness (1 − the drawing's value) at which each hatch layer begins: light tones are one
#: light layer along the form, only mid and dark tones are cross-hatched.
LAYER_TONES = (0.0, 0.4, 0.65)
#: Over how much darkness a hatch layer fades in past its tone.
TONE_RAMP = 0.12
#: In the darkest tones (from the first to the second darkness) up to this much more of the tone is
#: graphite rubbed into the paper instead of strokes: dense hatching over bare paper would bury the
#: photo's own detail (a window's lattice in dark wood) under stroke-and-gap noise, the rubbed
#: tone follows the photo pixel by pixel and the strokes on it read at a lower contrast.
DARK_RUB = (0.4, 0.85, 0.65)
#: Most of the paper any mix of pencil marks covers.
MOST_COVER = 0.97
#: Rows of a plane made at once where it is read a strip at a time (no image-size temporaries).
STRIP_ROWS = 256


def drawn_value(grey: np.ndarray, white: float, knee: float, out: np.ndarray | None = None) -> np.ndarray:
    """The value the drawing gives a luma ``grey``: as it is up to ``knee``, stretched above it to bare paper at ``white``.

    Into ``out`` if given (which may be ``grey`` itself, a temporary of the caller's), else a new plane.
    """
    knee = min(knee, white - 1e-3)
    above = grey > knee  # clip(where(grey ≤ knee, grey, knee + (grey − knee) · stretch), 0, 1), worked out in place
    value = grey.copy() if out is None else out
    if out is not None and out is not grey:
        np.copyto(value, grey)
    np.subtract(value, knee, out=value, where=above)
    np.multiply(value, (1.0 - knee) / (white - knee), out=value, where=above)
    np.add(value, knee, out=value, where=above)
    return np.clip(value, 0.0, 1.0, out=value)


def tone_weight(darkness: np.ndarray, tone: float) -> np.ndarray:
    """How much of a hatch layer that begins at ``tone`` each pixel of ``darkness`` has, in [0, 1]."""
    weight = darkness - tone  # in place from here: one temporary
    weight /= TONE_RAMP
    return np.clip(weight, 0.0, 1.0, out=weight)


def layer_density(darkness: np.ndarray, tones: np.ndarray, index: int, flat: np.ndarray) -> np.ndarray:
    """Hatch layer ``index``'s weight (:func:`tone_weight`), the mid-tones' cross-hatching moved to the first layer where
    the form is ``flat`` (an even tone of parallel strokes on a plain wall, not crossed strokes that read as texture);
    the darkest tones' layer stays crossed."""
    # in place from here, each plane let go once used: this runs beside the drawing's largest planes
    flat_here = np.subtract(tones[-1], darkness)
    flat_here /= TONE_RAMP
    np.clip(flat_here, 0.0, 1.0, out=flat_here)
    flat_here *= flat  # nearing the darkest tones, crossed again
    if index > 0:
        weight = tone_weight(darkness, tones[index])
        if index < len(tones) - 1:
            weight *= np.subtract(1.0, flat_here, out=flat_here)
        return weight
    weight = tone_weight(darkness, tones[0])
    if len(tones) > 2:
        crossing = tone_weight(darkness, tones[1])
        for tone in tones[2:-1]:
            crossing += tone_weight(darkness, tone)
        crossing *= flat_here
        weight += crossing
    return weight


def hatch_shares(darkness: np.ndarray, cover: np.ndarray, tones: np.ndarray, smudge: float) -> np.ndarray:
    """The optical density each hatch layer at full weight takes on: the marks' density (what ``cover``
    needs), less what is rubbed in (see :data:`DARK_RUB`), shared among the layers the tone has."""
    start, end, most = DARK_RUB
    rubbed = smudge + (1.0 - smudge) * most * np.clip((darkness - start) / (end - start), 0.0, 1.0)
    weights = 0
    for tone in tones:
        weights = weights + tone_weight(darkness, tone)
    density = -np.log1p(-cover)  # the optical density the marks must reach
    return (1.0 - rubbed) * density / np.maximum(weights, 1e-3)


def tone_darkness(grey: np.ndarray, width: float, white: float, knee: float) -> np.ndarray:
    """1 − the drawn value of ``grey`` blurred over half a stroke's ``width``: the darkness the drawing must reach.

    ``grey`` is the caller's to let go of (it is not alive beside the darkness' own planes)."""
    darkness = gaussian(grey, 0.5 * width)
    del grey
    darkness = drawn_value(darkness, white, knee, out=darkness)
    return np.subtract(1.0, darkness, out=darkness)


def cover_of(darkness: np.ndarray, pencil: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """How much of the paper pencils of colour ``pencil`` (H×W×3 or 1×1×3) must cover to reach ``darkness``, into ``out``
    if given (which may be ``darkness``); :data:`STRIP_ROWS` rows at a time, no image-size plane of the pencils' luma."""
    out = np.empty_like(darkness) if out is None else out
    for top in range(0, darkness.shape[0], STRIP_ROWS):
        rows = slice(top, top + STRIP_ROWS)
        room = luma(pencil[rows] if pencil.shape[0] > 1 else pencil)  # a single colour's 1×1 luma broadcasts
        room = np.subtract(1.0, room, out=room)
        room = np.maximum(room, 0.05, out=room)
        strip = np.divide(darkness[rows], room, out=out[rows])
        np.clip(strip, 0.0, MOST_COVER, out=strip)
    return out


def wide_gaussian_into(plane: np.ndarray, sigma: float, out: np.ndarray) -> np.ndarray:
    """:func:`.common.wide_gaussian` of ``plane`` written into ``out`` (the same calls, so the same values); ``out``
    may be ``plane``, which is read before it is written."""
    factor = sigma / 4.0
    h, w = plane.shape[:2]
    if factor <= 1.0 or min(h, w) / factor < 4:
        out[...] = gaussian(plane, sigma)
        return out
    small = cv2.resize(plane, (max(1, round(w / factor)), max(1, round(h / factor))), interpolation=cv2.INTER_AREA)
    return cv2.resize(gaussian(small, 4.0), (w, h), dst=out, interpolation=cv2.INTER_LINEAR)


def spill_limit(darkness: np.ndarray, length: float, out: np.ndarray) -> np.ndarray:
    """How much of the strokes each place keeps, in [0, 1], so that they stay in the region they describe; into ``out``.

    Strokes scattered on the dark side of an edge run on past it by up to half their length: the
    paper just beyond a figure's edge gets the figure's density of strokes on top of its own, a dark
    halo on a light or blurred backdrop. The strokes a place receives come from about a stroke's
    length around it, so where its own ``darkness`` (the tone's, :func:`.hatching.tone_darkness`) is below that
    neighbourhood's they are thinned by the ratio (the rubbed tone then makes up anything they leave too light).
    """
    around = wide_gaussian_into(darkness, length / 4, out)
    np.maximum(around, 0.02, out=around)
    limit = np.divide(darkness, around, out=around)
    return np.clip(limit, 0.0, 1.0, out=limit)
