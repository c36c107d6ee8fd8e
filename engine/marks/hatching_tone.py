"""How the drawing's tone is shared among the hatch layers and the graphite rubbed into the paper.

The photo's luma becomes the drawing's value (:func:`drawn_value`), its darkness (1 − the value)
decides which hatch layers a place has (:data:`LAYER_TONES`) and how much of the paper each must
cover (:func:`hatch_shares`); where the form is flat the mid-tones' crossing layer gives its share
to the first, so a plain wall is one layer of even strokes (:func:`layer_density`).
"""

from __future__ import annotations

import numpy as np

from .common import wide_gaussian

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


def spill_limit(darkness: np.ndarray, length: float, out: np.ndarray) -> np.ndarray:
    """How much of the strokes each place keeps, in [0, 1], so that they stay in the region they describe; into ``out``.

    Strokes scattered on the dark side of an edge run on past it by up to half their length: the
    paper just beyond a figure's edge gets the figure's density of strokes on top of its own, a dark
    halo on a light or blurred backdrop. The strokes a place receives come from about a stroke's
    length around it, so where its own ``darkness`` (the tone's, :func:`.hatching.tone_darkness`) is below that
    neighbourhood's they are thinned by the ratio (the rubbed tone then makes up anything they leave too light).
    """
    around = wide_gaussian(darkness, length / 4)
    np.maximum(around, 0.02, out=around)
    limit = np.divide(darkness, around, out=out)
    return np.clip(limit, 0.0, 1.0, out=limit)
