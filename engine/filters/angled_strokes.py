"""Angled strokes (after Photoshop's Angled Strokes: balance 50, length 15, sharpness 3).

The photo is repainted with diagonal strokes: light areas smeared along +45° (rising to the
right), dark areas along −45°, as Photoshop does. A smear is a mean along a diagonal line of
``length`` px; streaks of noise smeared the same way give each stroke its bristle texture, and an
unsharp mask sets how crisp the strokes are.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from ..marks.common import gaussian, luma
from .registry import register

#: Width of the luma band over which strokes turn from one direction to the other.
BLEND_BAND = 0.15

#: Contrast of the bristle streaks, relative to the image.
STREAK_CONTRAST = 0.06

#: Stroke length divided by the width of one bristle streak.
STROKES_PER_WIDTH = 15.0


def diagonal_mean(image: np.ndarray, length: float, rising: bool) -> np.ndarray:
    """Mean along a diagonal line of ``length`` px centred on each pixel (rising: +45°, y down).

    O(log length) adds: runs of 2^k taps are built by doubling (each run array shrinks to where it
    is defined; ``top`` is its first row in padded coordinates) and the binary digits of the tap
    count pick which runs make up the line.
    """
    n = max(1, int(round(length / np.sqrt(2.0))))
    h, w = image.shape[:2]
    dy = -1 if rising else 1
    run = cv2.copyMakeBorder(image, n, n, n, n, cv2.BORDER_REFLECT)
    span, taken, top, total = 1, 0, 0, None
    first = -(n // 2)  # tap offset of the line's first pixel from the centre
    while True:
        if n & span:
            r, c = n + (first + taken) * dy - top, n + first + taken
            piece = run[r : r + h, c : c + w]
            total = piece.copy() if total is None else total + piece
            taken += span
        if 2 * span > n:
            break
        rows = run.shape[0] - span
        if dy > 0:
            run = run[:rows, :-span] + run[span:, span:]
        else:
            run = run[span:, :-span] + run[:rows, span:]
            top += span
        span *= 2
    return total / np.float32(n)


@register(
    "angled_strokes",
    label="Angled strokes",
    help="Repainted in diagonal strokes: light areas one way, dark areas the other.",
    params=[
        Param("length", "float", 15.0, "stroke length", min=1.0, max=400.0, length=True, mark=True),
        Param("balance", "float", 50.0, "0: all strokes fall (−45°), 100: all rise (+45°)", min=0.0, max=100.0),
        Param("sharpness", "float", 3.0, "crispness of the strokes", min=0.0, max=10.0),
        seed_param("random seed for the bristle streaks"),
    ],
)
def angled_strokes(rgb: np.ndarray, *, length: float, balance: float, sharpness: float, seed: int) -> np.ndarray:
    """The photo smeared along diagonal strokes, light areas one way and dark areas the other, with bristle streaks
    and an unsharp mask for crispness."""
    h, w = rgb.shape[:2]
    # Bristles a few px wide: white noise blurred across, then smeared along each stroke.
    width = max(0.5, length / STROKES_PER_WIDTH)
    noise = gaussian(np.random.default_rng(seed).random((h, w), dtype=np.float32), width)
    # Light areas take the rising strokes; ``balance`` moves the luma at which the direction flips.
    rising = np.clip((luma(rgb) - np.float32(1.0 - balance / 100.0)) / BLEND_BAND + 0.5, 0.0, 1.0)[..., None]
    paint = rising * diagonal_mean(rgb, length, True) + (1.0 - rising) * diagonal_mean(rgb, length, False)
    streaks = rising[..., 0] * diagonal_mean(noise, length, True) + (1.0 - rising[..., 0]) * diagonal_mean(noise, length, False)
    # Normalised to a fixed contrast, whatever the stroke length and image size.
    streaks = (streaks - streaks.mean()) * np.float32(STREAK_CONTRAST / max(float(streaks.std()), 1e-6))
    paint = paint * (1.0 + streaks[..., None])
    blurred = gaussian(paint, max(1.0, length / 10.0))
    return paint + np.float32(sharpness / 5.0) * (paint - blurred)
