"""Compiled per-pixel loops (numba) behind the two interactive sliders: the lαβ colour
conversions of :mod:`..color` and the blend ramp of :mod:`.blend`.

Images are H×W×3 float32; each kernel does rows first..last−1 (see :mod:`..runtime.compiled`) in one pass
where numpy would make a temporary per step. A transfer curve is a table over [0, 1] of values and
slopes, interpolated linearly: 4096 steps are within 2e-5 of the sRGB curves and cost two loads
where the formula costs a pow; unlike the nearest entry, the result is continuous in the input.
"""

from __future__ import annotations

import numpy as np

from ..runtime.compiled import compiled


@compiled
def _table(curve, value):
    """curve(value) for a value clipped to [0, 1] (NaN read as 0), from the table ``curve``: row 0
    its values at steps 0, 1/n … 1, row 1 the slope (per step) from each to the next."""
    value = value if value > 0 else np.float32(0.0)
    value = value if value < 1 else np.float32(1.0)
    steps = value * np.float32(curve.shape[1] - 1)
    below = int(steps)
    return curve[0, below] + (steps - np.float32(below)) * curve[1, below]


@compiled
def srgb_to_lms(rgb, curve, matrix, offset, out, first, last):
    """out = matrix · curve(rgb) + offset per pixel: sRGB through linear light to LMS cone space, raised by ``offset``."""
    for y in range(first, last):
        for x in range(rgb.shape[1]):
            r = _table(curve, rgb[y, x, 0])
            g = _table(curve, rgb[y, x, 1])
            b = _table(curve, rgb[y, x, 2])
            for k in range(3):
                out[y, x, k] = matrix[k, 0] * r + matrix[k, 1] * g + matrix[k, 2] * b + offset


@compiled
def mix_to_log_lms(lab_kept, lab_other, alpha, matrix, out, first, last):
    """out = matrix · (ℓ_kept, α·α_kept + (1−α)·α_other, α·β_kept + (1−α)·β_other): the colour
    mix of two lαβ images (luminance from the first), taken back to log LMS."""
    rest = np.float32(1.0) - alpha
    for y in range(first, last):
        for x in range(lab_kept.shape[1]):
            lum = lab_kept[y, x, 0]
            a = alpha * lab_kept[y, x, 1] + rest * lab_other[y, x, 1]
            b = alpha * lab_kept[y, x, 2] + rest * lab_other[y, x, 2]
            for k in range(3):
                out[y, x, k] = matrix[k, 0] * lum + matrix[k, 1] * a + matrix[k, 2] * b


@compiled
def lms_to_srgb(lms, offset, matrix, curve, out, first, last):
    """out = curve(clip(matrix · (lms − offset), 0, 1)) per pixel: raised LMS to linear light to sRGB (out may be lms)."""
    for y in range(first, last):
        for x in range(lms.shape[1]):
            long, medium, short = lms[y, x, 0] - offset, lms[y, x, 1] - offset, lms[y, x, 2] - offset
            for k in range(3):
                out[y, x, k] = _table(curve, matrix[k, 0] * long + matrix[k, 1] * medium + matrix[k, 2] * short)


@compiled
def ramp_blend(base, src, fused, distance, width, out, first, last):
    """out = src + weight·(fused − src) where distance > 0 (inside Ω), base elsewhere, with
    weight = clip(1 − distance / width, 0, 1), and 1 for an infinite width. ``width`` is H×W
    (a single width comes as a broadcast view)."""
    for y in range(first, last):
        for x in range(base.shape[1]):
            d = distance[y, x]
            if d <= 0:
                for c in range(3):
                    out[y, x, c] = base[y, x, c]
                continue
            span = width[y, x]
            if np.isinf(span):  # the ends exactly: fused at weight 1, src at 0
                for c in range(3):
                    out[y, x, c] = fused[y, x, c]
                continue
            weight = np.float32(1.0) - d / span if span > d else np.float32(0.0)
            for c in range(3):
                out[y, x, c] = src[y, x, c] + weight * (fused[y, x, c] - src[y, x, c])
