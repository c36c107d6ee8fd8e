"""Stage 3, closing the level map so each region is a paintable shape (Brooks, Sec. 3.1)."""

from __future__ import annotations

import cv2
import numpy as np

from .errors import MixmediaError


def disk(radius: int) -> np.ndarray:
    """A disk structuring element of the given radius (uint8, (2r+1)²)."""
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def close_levels(labels: np.ndarray, n: int, radius: int = 5) -> np.ndarray:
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
    element = disk(radius)
    for k in range(1, n):
        region = (labels >= k).astype(np.uint8)
        if radius:
            # Pad so the closing treats the frame as neither foreground nor background.
            region = cv2.morphologyEx(region, cv2.MORPH_CLOSE, element, borderType=cv2.BORDER_REPLICATE)
        out[region.astype(bool)] = k
    return out
