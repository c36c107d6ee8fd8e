"""Stage 7, the colour control in Ruderman's lαβ space (Brooks, Sec. 3.4; Reinhard et al. 2001).

The work splits in two so a colour slider is interactive: :func:`rgb_to_lab` converts each image
once; :func:`mix_lab` is then one compiled pass, an exponential and another compiled pass per α
(:mod:`.fusion.pixel_kernels`: sRGB curves interpolated in tables, within 2e-5 of the formulas).
"""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np

from .fusion import pixel_kernels as kernels
from .runtime.compiled import in_bands
from .errors import MixmediaError

_RGB_TO_LMS = np.array([[0.3811, 0.5783, 0.0402], [0.1967, 0.7244, 0.0782], [0.0241, 0.1288, 0.8444]], np.float64)
_LMS_TO_LAB = np.diag([1 / np.sqrt(3), 1 / np.sqrt(6), 1 / np.sqrt(2)]) @ np.array([[1, 1, 1], [1, 1, -2], [1, -1, 0]])
#: natural-log LMS → lαβ (of log10 LMS), and back (so one cv2.log / cv2.exp does the logarithm).
_LN_LMS_TO_LAB = (_LMS_TO_LAB / np.log(10)).astype(np.float32)
_LAB_TO_LN_LMS = (np.linalg.inv(_LMS_TO_LAB) * np.log(10)).astype(np.float32)
_RGB_TO_LMS32 = _RGB_TO_LMS.astype(np.float32)
_LMS_TO_RGB = np.linalg.inv(_RGB_TO_LMS).astype(np.float32)
#: Added to LMS before the logarithm (and taken off after the exponential, so a conversion and its inverse are exact):
#: black stays finite, and near black, where a pixel's cone ratios are its noise (a JPEG's dark red and green
#: blotches), its chromatic channels go to grey. So the mix cannot carry a near-black photo's noise, as chroma,
#: onto a lighter painting: chroma moves onto another luminance as the ratio of the luminances raised by this
#: much, not as the bare ratio. Linear light (L* 3.6).
_OFFSET = np.float32(0.004)
#: The mix step by step, its float32 constants, for a host that builds the same mix of its own nodes (the add-on's
#: compositor group): linear RGB → LMS, the offset added before the logarithm, natural-log LMS → lαβ and back, the
#: offset taken off after the exponential, LMS → linear RGB.
LAB_MIX = SimpleNamespace(rgb_to_lms=_RGB_TO_LMS32, offset=float(_OFFSET), ln_lms_to_lab=_LN_LMS_TO_LAB,
                          lab_to_ln_lms=_LAB_TO_LN_LMS, lms_to_rgb=_LMS_TO_RGB)


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """sRGB → linear light (IEC 61966-2-1), clipped to [0, 1], as a new float32 array (in place on
    its own copy: Blender's image I/O runs it on every evaluation)."""
    curve = np.ascontiguousarray(np.clip(rgb, 0.0, 1.0), np.float32)
    low = curve <= 0.04045
    straight = curve[low] / 12.92
    curve += 0.055
    curve /= 1.055
    cv2.pow(curve, 2.4, dst=curve)
    curve[low] = straight
    return curve


def linear_to_srgb(lin: np.ndarray) -> np.ndarray:
    """Linear light → sRGB, clipped to [0, 1], as a new float32 array (in place on its own copy)."""
    curve = np.ascontiguousarray(np.clip(lin, 0.0, 1.0), np.float32)
    low = curve <= 0.0031308
    straight = curve[low] * 12.92
    cv2.pow(curve, 1 / 2.4, dst=curve)
    curve *= 1.055
    curve -= 0.055
    curve[low] = straight
    return curve


def _table(curve, steps: int = 4096) -> np.ndarray:
    """The 2 × (steps + 1) table of ``curve`` over [0, 1] that :mod:`.fusion.pixel_kernels` interpolates."""
    values = curve(np.linspace(0.0, 1.0, steps + 1)).astype(np.float64)
    return np.stack([values, np.append(np.diff(values), 0.0)]).astype(np.float32)


_SRGB_TO_LINEAR = _table(srgb_to_linear)
_LINEAR_TO_SRGB = _table(linear_to_srgb)


def _pixels(image: np.ndarray, what: str) -> np.ndarray:
    """``image`` as the kernels read it: H×W×3 float32 (a view of it where it already is)."""
    if image.ndim != 3 or image.shape[2] != 3:
        raise MixmediaError(f"colour: {what} must be H×W×3, got {image.shape}")
    return np.asarray(image, np.float32)


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] → Ruderman lαβ (from linear RGB through log10 of LMS raised by :data:`_OFFSET`), as a new array."""
    rgb = _pixels(rgb, "the image")
    lms = np.empty(rgb.shape, np.float32)
    in_bands(kernels.srgb_to_lms, 0, rgb.shape[0], rgb, _SRGB_TO_LINEAR, _RGB_TO_LMS32, _OFFSET, lms)
    cv2.log(lms, dst=lms)
    return cv2.transform(lms, _LN_LMS_TO_LAB)


def _log_lms_to_rgb(lms: np.ndarray) -> np.ndarray:
    """Natural-log LMS (a temporary of ours, overwritten) → sRGB in [0, 1]."""
    cv2.exp(lms, dst=lms)
    in_bands(kernels.lms_to_srgb, 0, lms.shape[0], lms, _OFFSET, _LMS_TO_RGB, _LINEAR_TO_SRGB, lms)
    return lms


def lab_to_rgb(lab: np.ndarray) -> np.ndarray:
    """lαβ → sRGB in [0, 1] (out-of-gamut colours clipped), as a new array."""
    return _log_lms_to_rgb(cv2.transform(_pixels(lab, "the lαβ image"), _LAB_TO_LN_LMS))


def mix_lab(lab_filtered: np.ndarray, lab_original: np.ndarray, alpha: float) -> np.ndarray:
    """The colour mix of two images already in lαβ (see :func:`color_mix`), back in sRGB."""
    if not 0.0 <= alpha <= 1.0:
        raise MixmediaError(f"colour mix: alpha must be in [0, 1], got {alpha}")
    lab_filtered, lab_original = _pixels(lab_filtered, "the filtered lαβ image"), _pixels(lab_original, "the original lαβ image")
    if lab_filtered.shape != lab_original.shape:
        raise MixmediaError(f"colour mix: filtered {lab_filtered.shape} and original {lab_original.shape} differ in size")
    lms = np.empty(lab_filtered.shape, np.float32)
    in_bands(kernels.mix_to_log_lms, 0, lms.shape[0], lab_filtered, lab_original, np.float32(alpha), _LAB_TO_LN_LMS, lms)
    return _log_lms_to_rgb(lms)


def color_mix(filtered: np.ndarray, original: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """``C = L_F + α (F − L_F) + (1 − α)(I − L_I)`` in lαβ.

    Keeps the filtered image's luminance ``l`` (its texture) and takes the chromatic channels
    α, β from the filter (``alpha = 1``) or from the original photo (``alpha = 0``), which also
    removes colour bleeding across fused regions.
    """
    return mix_lab(rgb_to_lab(filtered), rgb_to_lab(original), alpha)
