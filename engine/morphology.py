"""Stage 3, closing the level map so each region is a paintable shape (Brooks, Sec. 3.1)."""

from __future__ import annotations

import cv2
import numpy as np

from .errors import MixmediaError


def close_disk(mask: np.ndarray, radius: float) -> np.ndarray:
    """Morphological closing of a binary mask with a disk of ``radius`` px.

    Dilation and erosion are thresholds of Euclidean distance transforms (OpenCV's 5×5-mask
    approximation), so the cost per pixel does not grow with the radius — the closing radius
    scales with the image, and at 12 MP a structuring-element closing was ten times slower.
    Pixels beyond the frame count as neither inside nor outside.
    """
    region = mask.astype(np.uint8)
    if radius <= 0:
        return region.astype(bool)
    grown = cv2.distanceTransform(1 - region, cv2.DIST_L2, 5) <= radius
    return cv2.distanceTransform(grown.astype(np.uint8), cv2.DIST_L2, 5) > radius


def close_levels(labels: np.ndarray, n: int, radius: float = 5) -> np.ndarray:
    """The recursive closing cascade.

    For k = 1 … n−1, the binary image of (S_k ∪ … ∪ S_{n−1}) is closed with a disk of ``radius``
    → M_k; the result composites M_0 (the whole image), then M_1, M_2, … in order, so a pixel
    carries the highest k whose M_k covers it.
    """
    if labels.dtype != np.uint8 or labels.ndim != 2:
        raise MixmediaError(f"close: expected a uint8 H×W level map, got {labels.dtype} {labels.shape}")
    if radius < 0:
        raise MixmediaError(f"close: radius must be ≥ 0, got {radius}")
    out = np.zeros_like(labels)
    for k in range(1, n):
        out[close_disk(labels >= k, radius)] = k
    return out
