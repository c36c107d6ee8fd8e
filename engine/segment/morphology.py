"""Stage 3, closing the level map so each region is a paintable shape (Brooks, Sec. 3.1)."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import MixmediaError


def close_disk(mask: np.ndarray, radius: float) -> np.ndarray:
    """Morphological closing of a binary mask with a disk of ``radius`` px.

    Dilation and erosion are thresholds of Euclidean distance transforms (OpenCV's 5×5-mask
    approximation), so the cost per pixel does not grow with the radius — the closing radius
    scales with the image, so on a large image a structuring-element closing, whose cost grows with its
    area, would be far slower.
    Pixels beyond the frame count as neither inside nor outside.
    """
    region = mask.astype(np.uint8)
    if radius <= 0:
        return region.astype(bool)
    grown = cv2.distanceTransform(1 - region, cv2.DIST_L2, 5) <= radius
    return cv2.distanceTransform(grown.astype(np.uint8), cv2.DIST_L2, 5) > radius


#: The top level, the finest detail, is closed over this many times the radius: its marks (wrinkles,
#: lettering, stars on a flag) lie further apart than the holes of the levels below, and the region
#: they make is the area they cover, not a lace of strips along each edge.
TOP_LEVEL_GROWTH = 2.0


def open_disk(mask: np.ndarray, radius: float) -> np.ndarray:
    """Morphological opening of a binary mask with a disk of ``radius`` px: what is narrower than the disk goes.

    Like :func:`close_disk`, thresholds of distance transforms; the frame counts as neither inside
    nor outside, so a region on the border is not worn away from it.
    """
    region = mask.astype(np.uint8)
    if radius <= 0:
        return region.astype(bool)
    core = cv2.distanceTransform(region, cv2.DIST_L2, 5) > radius
    return (cv2.distanceTransform(1 - core.astype(np.uint8), cv2.DIST_L2, 5) <= radius) & mask


def close_levels(labels: np.ndarray, n: int, radius: float = 5) -> np.ndarray:
    """The recursive closing cascade, each closed region then opened.

    For k = 1 … n−1, the binary image of (S_k ∪ … ∪ S_{n−1}) is closed with a disk of ``radius``
    (the top level, k = n−1, with :data:`TOP_LEVEL_GROWTH` times that) and opened with a disk of
    ``radius`` → M_k; the result composites M_0 (the whole image), then M_1, M_2, … in order, so a
    pixel carries the highest k whose M_k covers it. The opening is not in the paper: it drops the
    slivers along edges that are narrower than the disk, which would be all seam — a medium's marks
    fade in over about that width (the fuse's texture fade), so in a sliver they only ever show as
    stripes.
    """
    if labels.dtype != np.uint8 or labels.ndim != 2:
        raise MixmediaError(f"close: expected a uint8 H×W level map, got {labels.dtype} {labels.shape}")
    if radius < 0:
        raise MixmediaError(f"close: radius must be ≥ 0, got {radius}")
    out = np.zeros_like(labels)
    for k in range(1, n):
        closing = radius * (TOP_LEVEL_GROWTH if k == n - 1 else 1.0)
        out[open_disk(close_disk(labels >= k, closing), radius)] = k
    return out
