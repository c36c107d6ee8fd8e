"""Angled strokes (after Photoshop's Angled Strokes: balance 50, length 15, sharpness 3), laid along the form.

Photoshop smears light areas along +45° and dark areas along −45°, whatever the picture shows, so strokes cut
across contours. Here the strokes follow the form: their direction is the edge tangent flow (the minor eigenvector
of the structure tensor at the stroke's scale, :func:`~mixmedia.engine.marks.flow.edge_tangent_flow`), and the
Photoshop pair of directions survives where the form does not decide: light areas take the flow itself, dark areas
the flow turned by 90° × (1 − form), form being how clearly the photo has an edge there (its smoothed gradient
against the photo's strongest). On a clean contour both run along it; in open areas, where the flow falls
back to its 45° prior, light strokes rise and dark ones fall, crossing as Photoshop's do.

A stroke is a mean along a straight line of ``length`` px through each pixel in its direction (a numba kernel, one
pass for the colour and the bristle noise); streaks of noise smeared the same way give each stroke its bristle
texture, and an unsharp mask sets how crisp the strokes are.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from ..marks.common import gaussian, luma, shrink
from ..marks.flow import edge_tangent_flow
from ..runtime.compiled import compiled, in_bands
from .registry import register

#: Width of the luma band over which strokes turn from one direction to the other.
BLEND_BAND = 0.15

#: Contrast of the bristle streaks, relative to the image.
STREAK_CONTRAST = 0.06

#: Stroke length divided by the width of one bristle streak.
STROKES_PER_WIDTH = 15.0

#: The flow is found on a copy shrunk by this factor (it is smooth at the stroke's scale), at this share of the length.
FLOW_SHRINK = 2.0
FLOW_SCALE = 0.4

#: Weight of the flow's 45° prior (edge_tangent_flow's ``prior``): strong enough that a plain sky's faint noise
#: does not steer the strokes into swirls.
FLOW_PRIOR = 0.2

#: The smoothed gradient at this percentile of the photo's counts as full form (dark strokes then follow it too).
FORM_PERCENTILE = 75

#: Sobel gradient energies (8 × the luma's slope per px) of noise, which is no form, and the least that is full form.
FORM_NOISE = 0.04
FORM_FULL = 0.12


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
    source = np.stack([rgb[..., 0], rgb[..., 1], rgb[..., 2], noise])
    smeared = np.empty_like(source)
    half = max(0, int(round((length - 1) / 2)))
    in_bands(_smear_rows, 0, h, source, flow.tx, flow.ty, form_strength(small, sigma), dark.astype(np.float32),
             np.float32(flow.shape[0] / h), np.float32(flow.shape[1] / w), half, smeared)
    streaks = smeared[3]
    # Normalised to a fixed contrast, whatever the stroke length and image size.
    streaks = (streaks - streaks.mean()) * np.float32(STREAK_CONTRAST / max(float(streaks.std()), 1e-6))
    paint = np.dstack([smeared[c] * (1.0 + streaks) for c in range(3)])
    blurred = gaussian(paint, max(1.0, length / 10.0))
    return paint + np.float32(sharpness / 5.0) * (paint - blurred)


def form_strength(grey: np.ndarray, sigma: float) -> np.ndarray:
    """In [0, 1]: how clearly the photo has an edge at the strokes' scale (its smoothed gradient against the photo's
    top quarter, never below :data:`FORM_FULL`, less what noise gives), so the flow's prior direction in open areas,
    and the grain of a plain wall, do not count as form."""
    smooth = gaussian(grey, 1.0)
    gx, gy = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    strength = np.sqrt(gaussian(gx * gx + gy * gy, 2.0 * sigma))  # the tensor's energy: no dip on a ridge's crest
    top = max(float(np.percentile(strength[::2, ::2], FORM_PERCENTILE)), FORM_FULL)
    return np.clip((strength - np.float32(FORM_NOISE)) / np.float32(top - FORM_NOISE), 0.0, 1.0)


@compiled
def _smear_rows(source, tx, ty, form, dark, scale_y, scale_x, half, out, first, last):
    """Mean of the four planes of ``source`` over the 2·half + 1 pixels nearest a straight line through each pixel
    (clamped to the frame), along the flow (read at the pixel's place in the smaller flow field) turned by
    90° × dark × (1 − form)."""
    _, h, w = source.shape
    fh, fw = tx.shape
    taps = 2 * half + 1
    for y in range(first, last):
        fy = min(int(y * scale_y), fh - 1)
        for x in range(w):
            fx = min(int(x * scale_x), fw - 1)
            turn = 0.5 * np.pi * dark[y, x] * (1.0 - form[fy, fx])
            cos, sin = np.cos(turn), np.sin(turn)
            dx = tx[fy, fx] * cos + ty[fy, fx] * sin  # turned anticlockwise on screen
            dy = ty[fy, fx] * cos - tx[fy, fx] * sin
            s0 = s1 = s2 = s3 = 0.0
            for k in range(-half, half + 1):
                sx = min(max(int(x + k * dx + 0.5 + w) - w, 0), w - 1)  # + w − w: rounds negatives down too
                sy = min(max(int(y + k * dy + 0.5 + h) - h, 0), h - 1)
                s0 += source[0, sy, sx]
                s1 += source[1, sy, sx]
                s2 += source[2, sy, sx]
                s3 += source[3, sy, sx]
            out[0, y, x] = s0 / taps
            out[1, y, x] = s1 / taps
            out[2, y, x] = s2 / taps
            out[3, y, x] = s3 / taps
