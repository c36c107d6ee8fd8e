"""Stage 7, the colour control in Ruderman's lαβ space (Brooks, Sec. 3.4; Reinhard et al. 2001)."""

from __future__ import annotations

import numpy as np

from .errors import MixmediaError

_RGB_TO_LMS = np.array([[0.3811, 0.5783, 0.0402], [0.1967, 0.7244, 0.0782], [0.0241, 0.1288, 0.8444]], np.float32)
_LMS_TO_LAB = (np.diag([1 / np.sqrt(3), 1 / np.sqrt(6), 1 / np.sqrt(2)]) @ np.array([[1, 1, 1], [1, 1, -2], [1, -1, 0]])).astype(np.float32)
_LAB_TO_LMS = np.linalg.inv(_LMS_TO_LAB).astype(np.float32)
_LMS_TO_RGB = np.linalg.inv(_RGB_TO_LMS).astype(np.float32)
#: Floor on LMS before the logarithm, so black stays finite.
_EPS = 1e-4


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    rgb = np.clip(rgb, 0.0, 1.0)
    return np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(lin: np.ndarray) -> np.ndarray:
    lin = np.clip(lin, 0.0, 1.0)
    return np.where(lin <= 0.0031308, lin * 12.92, 1.055 * lin ** (1 / 2.4) - 0.055).astype(np.float32)


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] → Ruderman lαβ (from linear RGB through log10 LMS)."""
    lms = srgb_to_linear(rgb) @ _RGB_TO_LMS.T
    return np.log10(np.maximum(lms, _EPS)) @ _LMS_TO_LAB.T


def lab_to_rgb(lab: np.ndarray) -> np.ndarray:
    lms = 10.0 ** (lab @ _LAB_TO_LMS.T)
    return linear_to_srgb(lms @ _LMS_TO_RGB.T)


def color_mix(filtered: np.ndarray, original: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """``C = L_F + α (F − L_F) + (1 − α)(I − L_I)`` in lαβ.

    Keeps the filtered image's luminance ``l`` (its texture) and takes the chromatic channels
    α, β from the filter (``alpha = 1``) or from the original photo (``alpha = 0``), which also
    removes colour bleeding across fused regions.
    """
    if filtered.shape != original.shape:
        raise MixmediaError(f"colour mix: filtered {filtered.shape} and original {original.shape} differ in size")
    if not 0.0 <= alpha <= 1.0:
        raise MixmediaError(f"colour mix: alpha must be in [0, 1], got {alpha}")
    lab_f = rgb_to_lab(filtered)
    lab_i = rgb_to_lab(original)
    mixed = lab_f.copy()
    mixed[..., 1:] = alpha * lab_f[..., 1:] + (1.0 - alpha) * lab_i[..., 1:]
    return lab_to_rgb(mixed)
