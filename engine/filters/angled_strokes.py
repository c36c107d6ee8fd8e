"""Angled strokes (after Photoshop's Angled Strokes: balance 50, length 15, sharpness 3), laid along the form.

Photoshop smears light areas along +45° and dark areas along −45°, whatever the picture shows, so strokes cut
across contours. Here the strokes follow the form: their direction is the edge tangent flow (the minor eigenvector
of the structure tensor at the stroke's scale, :func:`~mixmedia.engine.marks.flow.edge_tangent_flow`), and the
Photoshop pair of directions survives where the form does not decide: light areas take the flow itself, dark areas
the flow turned by 90° × (1 − form), form being how clearly the photo has an edge there (its smoothed gradient
against the photo's strongest). On a clean contour both run along it; in open areas, where the flow falls
back to its 45° prior, light strokes rise and dark ones fall, crossing as Photoshop's do.

A stroke is a mean along a straight line of ``length`` px through each pixel in its direction
(:func:`~mixmedia.engine.marks.along_flow.smear_along`, one pass for the colour and the bristle noise); streaks of
noise smeared the same way give each stroke its bristle texture, and an unsharp mask sets how crisp the strokes are.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from ..marks.common import gaussian, luma, shrink
from ..marks.along_flow import form_strength, smear_along
from ..marks.flow import edge_tangent_flow
from .registry import register

#: Width of the luma band over which strokes turn from one direction to the other.
BLEND_BAND = 0.15

#: Contrast of the bristle streaks, relative to the image.
STREAK_CONTRAST = 0.06

#: Stroke length divided by the width of one bristle streak.
STROKES_PER_WIDTH = 15.0

#: Samples along a stroke (fewer than its pixels on long strokes: the smear has no detail finer than a bristle).
TAPS_PER_STROKE = 10.0

#: The flow is found on a copy shrunk by this factor (it is smooth at the stroke's scale), at this share of the length.
FLOW_SHRINK = 2.0
FLOW_SCALE = 0.4

#: Weight of the flow's 45° prior (edge_tangent_flow's ``prior``): strong enough that a plain sky's faint noise
#: does not steer the strokes into swirls.
FLOW_PRIOR = 0.2


@register(
    "angled_strokes",
    label="Angled strokes",
    help="Repainted in strokes along the forms; where the form does not decide, light areas rise and dark areas fall.",
    params=[
        Param("length", "float", 15.0, "stroke length", min=1.0, max=400.0, length=True, mark=True),
        Param("balance", "float", 50.0, "how much of the picture counts as light (takes the flow itself): 0 none, 100 all",
              min=0.0, max=100.0),
        Param("sharpness", "float", 3.0, "crispness of the strokes", min=0.0, max=10.0),
        seed_param("random seed for the bristle streaks"),
    ],
)
def angled_strokes(rgb: np.ndarray, *, length: float, balance: float, sharpness: float, seed: int) -> np.ndarray:
    """The photo smeared along strokes that follow its edge flow (dark areas turned across it where the flow is weak),
    with bristle streaks and an unsharp mask for crispness."""
    h, w = rgb.shape[:2]
    grey = luma(rgb)
    factor = FLOW_SHRINK if min(h, w) >= 32 else 1.0
    small = shrink(grey, factor)
    sigma = max(1.0, FLOW_SCALE * length / factor)
    flow = edge_tangent_flow(small, sigma, prior_angle=45.0, prior=FLOW_PRIOR)
    # Light areas take the flow; ``balance`` moves the luma at which dark areas turn.
    dark = 1.0 - np.clip((grey - np.float32(1.0 - balance / 100.0)) / BLEND_BAND + 0.5, 0.0, 1.0)
    width = max(0.5, length / STROKES_PER_WIDTH)  # bristles a few px wide: white noise blurred across
    noise = gaussian(np.random.default_rng(seed).random((h, w), dtype=np.float32), width)
    source = np.dstack([rgb, noise])
    smeared = smear_along(source, flow, (length - 1) / 2, step=max(1.0, length / TAPS_PER_STROKE),
                          form=form_strength(small, sigma), turned=dark, turn=np.pi / 2)
    streaks = smeared[..., 3]
    # Normalised to a fixed contrast, whatever the stroke length and image size.
    streaks = (streaks - streaks.mean()) * np.float32(STREAK_CONTRAST / max(float(streaks.std()), 1e-6))
    paint = smeared[..., :3] * (1.0 + streaks[..., None])
    blurred = gaussian(paint, max(1.0, length / 10.0))
    return paint + np.float32(sharpness / 5.0) * (paint - blurred)
