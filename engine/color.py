"""Stage 7, the colour control in Ruderman's lαβ space (Brooks, Sec. 3.4; Reinhard et al. 2001).

The work splits in two so a colour slider is interactive: :func:`rgb_to_lab` converts each image
once; :func:`mix_lab` is then a handful of OpenCV passes per α.
"""

from __future__ import annotations

import cv2
import numpy as np

from .errors import MixmediaError

_RGB_TO_LMS = np.array([[0.3811, 0.5783, 0.0402], [0.1967, 0.7244, 0.0782], [0.0241, 0.1288, 0.8444]], np.float64)
_LMS_TO_LAB = np.diag([1 / np.sqrt(3), 1 / np.sqrt(6), 1 / np.sqrt(2)]) @ np.array([[1, 1, 1], [1, 1, -2], [1, -1, 0]])
#: natural-log LMS → lαβ (of log10 LMS), and back (so one cv2.log / cv2.exp does the logarithm).
_LN_LMS_TO_LAB = (_LMS_TO_LAB / np.log(10)).astype(np.float32)
_LAB_TO_LN_LMS = (np.linalg.inv(_LMS_TO_LAB) * np.log(10)).astype(np.float32)
_RGB_TO_LMS32 = _RGB_TO_LMS.astype(np.float32)
_LMS_TO_RGB = np.linalg.inv(_RGB_TO_LMS).astype(np.float32)
#: Floor on LMS before the logarithm, so black stays finite.
_EPS = 1e-4


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    curve = np.ascontiguousarray(np.clip(rgb, 0.0, 1.0), np.float32)
    low = curve <= 0.04045
    straight = curve[low] / 12.92
    curve += 0.055
    curve /= 1.055
    cv2.pow(curve, 2.4, dst=curve)
    curve[low] = straight
    return curve


def linear_to_srgb(lin: np.ndarray) -> np.ndarray:
    """Linear light → sRGB, as a new contiguous float32 array."""
    return _linear_to_srgb_in_place(np.ascontiguousarray(lin, np.float32).copy())


def _linear_to_srgb_in_place(lin: np.ndarray) -> np.ndarray:
    """:func:`linear_to_srgb` reusing ``lin`` (contiguous float32, a temporary of ours) as the result."""
    np.clip(lin, 0.0, 1.0, out=lin)
    low = lin <= 0.0031308
    straight = lin[low] * 12.92
    cv2.pow(lin, 1 / 2.4, dst=lin)
    lin *= 1.055
    lin -= 0.055
    lin[low] = straight
    return lin


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] → Ruderman lαβ (from linear RGB through log10 LMS), working in place."""
    lms = cv2.transform(srgb_to_linear(rgb), _RGB_TO_LMS32)
    np.maximum(lms, _EPS, out=lms)
    cv2.log(lms, dst=lms)
    return cv2.transform(lms, _LN_LMS_TO_LAB, dst=lms)


def lab_to_rgb(lab: np.ndarray) -> np.ndarray:
    lms = cv2.transform(np.ascontiguousarray(lab, np.float32), _LAB_TO_LN_LMS)
    cv2.exp(lms, dst=lms)
    return _linear_to_srgb_in_place(cv2.transform(lms, _LMS_TO_RGB, dst=lms))


def mix_lab(lab_filtered: np.ndarray, lab_original: np.ndarray, alpha: float) -> np.ndarray:
    """The colour mix of two images already in lαβ (see :func:`color_mix`), back in sRGB."""
    if not 0.0 <= alpha <= 1.0:
        raise MixmediaError(f"colour mix: alpha must be in [0, 1], got {alpha}")
    mixed = cv2.addWeighted(lab_filtered, alpha, lab_original, 1.0 - alpha, 0.0)
    mixed[..., 0] = lab_filtered[..., 0]
    return lab_to_rgb(mixed)


def color_mix(filtered: np.ndarray, original: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """``C = L_F + α (F − L_F) + (1 − α)(I − L_I)`` in lαβ.

    Keeps the filtered image's luminance ``l`` (its texture) and takes the chromatic channels
    α, β from the filter (``alpha = 1``) or from the original photo (``alpha = 0``), which also
    removes colour bleeding across fused regions.
    """
    if filtered.shape != original.shape:
        raise MixmediaError(f"colour mix: filtered {filtered.shape} and original {original.shape} differ in size")
    return mix_lab(rgb_to_lab(filtered), rgb_to_lab(original), alpha)
