"""Means along straight segments of the edge tangent flow, and how clearly a photo has a form to follow.

:func:`smear_along` averages planes over a straight segment through each pixel in the direction of the flow (read
at the pixel's place in a flow field found on a shrunk copy), optionally turned where the photo has no form: one
pass of a numba kernel for any number of planes, nearest-pixel taps. It is the cheap cousin of a line integral
convolution (:func:`mixmedia.engine.marks.flow.line_integral_convolution`): it does not bend with the streamline, which
over a stroke's length the eye does not miss, at a fraction of the cost. :func:`form_strength` says where the flow
is the photo's own and where it is only its prior.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..runtime.compiled import compiled, in_bands
from .common import gaussian
from .flow import Flow

#: The smoothed gradient at this percentile of the photo's counts as full form.
FORM_PERCENTILE = 75

#: Sobel gradient energies (8 × the luma's slope per px) of noise, which is no form, and the least that is full form.
FORM_NOISE = 0.04
FORM_FULL = 0.12


def form_strength(grey: np.ndarray, sigma: float) -> np.ndarray:
    """In [0, 1]: how clearly ``grey`` has an edge at the scale ``sigma`` (its smoothed gradient against the photo's
    top quarter, never below :data:`FORM_FULL`, less what noise gives), so a flow's prior direction in open areas,
    and the grain of a plain wall, do not count as form."""
    smooth = gaussian(grey, 1.0)
    gx, gy = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    strength = np.sqrt(gaussian(gx * gx + gy * gy, 2.0 * sigma))  # the tensor's energy: no dip on a ridge's crest
    top = max(float(np.percentile(strength[::2, ::2], FORM_PERCENTILE)), FORM_FULL)
    return np.clip((strength - np.float32(FORM_NOISE)) / np.float32(top - FORM_NOISE), 0.0, 1.0)


def smear_along(source: np.ndarray, flow: Flow, half: float, *, step: float = 1.0, form: np.ndarray | None = None,
                turned: np.ndarray | None = None, turn: float = 0.0) -> np.ndarray:
    """H×W×C float32: each channel of ``source`` (H×W×C, channels interleaved: one cache line per tap) averaged
    over the pixels nearest the points ``step`` px apart on a straight segment reaching ``half`` px each way from each
    pixel (clamped to the frame), along ``flow`` (of ``source``'s size or smaller). A step over 1 px suits planes
    with no detail finer than it along the flow.

    Where ``turned`` (H×W in [0, 1]) is given, the direction there is turned by ``turn`` radians × ``turned`` ×
    (1 − ``form``), ``form`` (of the flow's size) being :func:`form_strength`: strokes keep to a clear edge and turn
    only where the photo has none.
    """
    h, w, _ = source.shape
    if turned is None:
        turned, form, turn = np.zeros((1, 1), np.float32), np.ones(flow.shape, np.float32), 0.0
    out = np.empty_like(source)
    in_bands(_smear_rows, 0, h, np.ascontiguousarray(source, dtype=np.float32), flow.tx, flow.ty, form.astype(np.float32),
             turned.astype(np.float32), np.float32(turn), np.float32(flow.shape[0] / h), np.float32(flow.shape[1] / w),
             max(0, int(round(half / step))), np.float32(step), out)
    return out


@compiled
def _smear_rows(source, tx, ty, form, turned, turn, scale_y, scale_x, half, step, out, first, last):
    h, w, channels = source.shape
    fh, fw = tx.shape
    taps = 2 * half + 1
    varies = turned.shape[0] == h and turned.shape[1] == w
    total = np.empty(channels, np.float32)
    for y in range(first, last):
        fy = min(int(y * scale_y), fh - 1)
        for x in range(w):
            fx = min(int(x * scale_x), fw - 1)
            dx, dy = tx[fy, fx], ty[fy, fx]
            if varies:
                angle = turn * turned[y, x] * (1.0 - form[fy, fx])
                cos, sin = np.cos(angle), np.sin(angle)
                dx, dy = dx * cos + dy * sin, dy * cos - dx * sin  # turned anticlockwise on screen
            total[:] = 0.0
            for i in range(taps):
                k = (i - half) * step
                sx = min(max(int(x + k * dx + 0.5 + w) - w, 0), w - 1)  # + w − w: rounds negatives down too
                sy = min(max(int(y + k * dy + 0.5 + h) - h, 0), h - 1)
                for c in range(channels):
                    total[c] += source[sy, sx, c]
            for c in range(channels):
                out[y, x, c] = total[c] / taps
