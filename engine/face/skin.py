"""Skin in log-opponent colour (Fleck, Forsyth & Bregler), with texture from the detail map.

The log-opponent axes are ``I = L(G)``, ``Rg = L(R) − L(G)``, ``By = L(B) − (L(R) + L(G)) / 2`` with
``L(x) = 105 log10(x + 1)`` on 0–255 values; hue is ``atan2(Rg, By)`` in degrees and saturation
``hypot(Rg, By)``. The published ranges (hue 110–170, saturation ≥ 20) miss pale faces such as
the astronaut's (saturation ≈ 14), so the default rule here is looser and serves only as a
*prior*: it says where a face may be. :class:`SkinModel` then adapts the colour to each face found.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..segment.detail import detail_map


def log_opponent(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(I, Rg, By) float32 planes of an sRGB float image."""
    logs = 105.0 * np.log10(rgb.astype(np.float32) * 255.0 + 1.0)
    r, g, b = logs[..., 0], logs[..., 1], logs[..., 2]
    return g, r - g, b - 0.5 * (r + g)


def hue_saturation(rg: np.ndarray, by: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Log-opponent hue in degrees (−180..180] and saturation."""
    return np.degrees(np.arctan2(rg, by)), np.hypot(rg, by)


def skin_mask(
    rgb: np.ndarray,
    *,
    hue_min: float = 110.0,
    hue_max: float = 170.0,
    sat_min: float = 6.0,
    sat_max: float = 130.0,
    texture_max: float = 0.35,
) -> np.ndarray:
    """Pixels whose log-opponent hue and saturation are skin-like and whose detail is low.

    Texture is the Laplacian-pyramid detail map (4 levels), in luma units.
    """
    _, rg, by = log_opponent(rgb)
    return skin_rule(rg, by, detail_map(rgb, levels=4), hue_min=hue_min, hue_max=hue_max,
                     sat_min=sat_min, sat_max=sat_max, texture_max=texture_max)


def skin_rule(rg: np.ndarray, by: np.ndarray, texture: np.ndarray, *, hue_min: float, hue_max: float,
              sat_min: float, sat_max: float, texture_max: float) -> np.ndarray:
    """:func:`skin_mask` on planes already computed."""
    hue, sat = hue_saturation(rg, by)
    return (hue >= hue_min) & (hue <= hue_max) & (sat >= sat_min) & (sat <= sat_max) & (texture <= texture_max)


def median_skin(skin: np.ndarray, size: int) -> np.ndarray:
    """Pixels with at least half skin in a ``size``×``size`` neighbourhood, holes filled.

    The median of a binary image is a box mean thresholded at one half, which OpenCV does in O(1).
    """
    from scipy import ndimage

    size = max(1, int(size))
    share = cv2.blur(skin.astype(np.float32), (size, size), borderType=cv2.BORDER_REFLECT)
    return ndimage.binary_fill_holes(share >= 0.5)


@dataclass(frozen=True)
class SkinModel:
    """A Gaussian in (Rg, By) fitted to the skin of one face: the colour rule adapted to the image."""

    mean: np.ndarray
    inverse_cov: np.ndarray

    @classmethod
    def fit(cls, rg: np.ndarray, by: np.ndarray, trim: float = 2.5) -> "SkinModel":
        """Robust fit: median and MAD first, samples beyond ``trim`` robust deviations dropped
        (eyes, brows, teeth), then the mean and covariance of the rest."""
        samples = np.stack([rg.ravel(), by.ravel()], axis=1).astype(np.float64)
        centre = np.median(samples, axis=0)
        spread = 1.4826 * np.median(np.abs(samples - centre), axis=0) + 1e-3
        keep = np.all(np.abs(samples - centre) <= trim * spread, axis=1)
        kept = samples[keep] if keep.sum() >= 8 else samples
        cov = np.cov(kept, rowvar=False) + np.eye(2) * 0.25
        return cls(kept.mean(axis=0), np.linalg.inv(cov))

    def distance(self, rg: np.ndarray, by: np.ndarray) -> np.ndarray:
        """Mahalanobis distance of every pixel from the face's skin colour."""
        d = np.stack([rg - self.mean[0], by - self.mean[1]], axis=-1)
        q = np.einsum("...i,ij,...j->...", d, self.inverse_cov, d)
        return np.sqrt(np.maximum(q, 0.0)).astype(np.float32)
