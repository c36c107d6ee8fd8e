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


def close_levels(labels: np.ndarray, n: int, radius: float = 5, min_area: float = 0.0) -> np.ndarray:
    """The recursive closing cascade, each closed region then opened.

    For k = 1 … n−1, the binary image of (S_k ∪ … ∪ S_{n−1}) is closed with a disk of ``radius``
    (the top level, k = n−1, with :data:`TOP_LEVEL_GROWTH` times that) and opened with a disk of
    ``radius`` → M_k; the result composites M_0 (the whole image), then M_1, M_2, … in order, so a
    pixel carries the highest k whose M_k covers it. The opening is not in the paper: it drops the
    slivers along edges that are narrower than the disk, which would be all seam — a medium's marks
    fade in over about that width (the fuse's texture fade), so in a sliver they only ever show as
    stripes. With ``min_area`` > 0 the pieces smaller than that fraction of the map are then merged
    into the levels around them (:func:`merge_islands`).
    """
    if labels.dtype != np.uint8 or labels.ndim != 2:
        raise MixmediaError(f"close: expected a uint8 H×W level map, got {labels.dtype} {labels.shape}")
    if radius < 0:
        raise MixmediaError(f"close: radius must be ≥ 0, got {radius}")
    out = np.zeros_like(labels)
    for k in range(1, n):
        closing = radius * (TOP_LEVEL_GROWTH if k == n - 1 else 1.0)
        out[open_disk(close_disk(labels >= k, closing), radius)] = k
    return merge_islands(out, min_area * out.size) if min_area > 0 else out


#: Passes of :func:`merge_islands` at most: a piece merged into a piece that is itself merged away needs another.
MERGE_PASSES = 6


def merge_islands(labels: np.ndarray, min_pixels: float, keep: np.ndarray | None = None) -> np.ndarray:
    """The level map with every piece smaller than ``min_pixels`` given the level around it, as a new array.

    A piece is an 8-connected set of pixels of one level; it takes the level most of the pixels just
    outside it (its 4-neighbours) carry. A region smaller than a mark's footprint cannot read as a medium: its few marks
    are a spot of one medium inside another (a mould spot) or a crumb along an edge. Pixels of ``keep``
    (bool H×W, a face) are never changed nor merged, and give their level only to a piece they alone surround.

    Pieces are merged smallest first. A piece that joined nothing but other small pieces may still be small:
    another pass then looks again, only around those pieces (what reaches beyond them joins a region that
    never was small).
    """
    if labels.dtype != np.uint8 or labels.ndim != 2:
        raise MixmediaError(f"close: expected a uint8 H×W level map, got {labels.dtype} {labels.shape}")
    if min_pixels < 0:
        raise MixmediaError(f"close: the smallest piece must be ≥ 0 pixels, got {min_pixels}")
    out = labels.copy()
    window = (slice(0, out.shape[0]), slice(0, out.shape[1]))
    for _ in range(MERGE_PASSES if min_pixels > 0 else 0):
        islands, owners = _islands(out, min_pixels, keep, window)
        again = []
        for _, box, piece in sorted(islands, key=lambda island: island[0]):
            joined = _merge(out, box, piece, owners, keep)
            again += [box] + [islands[number - 1][1] for number in joined] if joined else []
        if not again:
            break
        window = _around(again, out.shape)
    return out


def _around(boxes: list, shape: tuple[int, int]) -> tuple[slice, slice]:
    """The box holding ``boxes`` and a pixel more on each side, within ``shape``."""
    top, left = min(b[0].start for b in boxes), min(b[1].start for b in boxes)
    bottom, right = max(b[0].stop for b in boxes), max(b[1].stop for b in boxes)
    return slice(max(0, top - 1), min(shape[0], bottom + 1)), slice(max(0, left - 1), min(shape[1], right + 1))


def _islands(labels: np.ndarray, min_pixels: float, keep: np.ndarray | None, window: tuple[slice, slice]):
    """(area, bounding box, mask in the box) of every piece in ``window`` smaller than ``min_pixels`` outside ``keep``,
    and a map of their numbers (from 1, 0 elsewhere). A piece that touches an edge of ``window`` inside the frame is
    not counted: it reaches beyond the window."""
    rows, cols = window
    owners = np.zeros(labels.shape, np.int32)
    found, view = [], labels[window]
    inside_frame = (cols.start > 0, rows.start > 0, cols.stop < labels.shape[1], rows.stop < labels.shape[0])
    for level in range(int(view.max()) + 1):
        region = view == level
        if keep is not None:
            region &= ~keep[window]
        _, pieces, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(region.view(np.uint8), 8, cv2.CV_32S,
                                                                              cv2.CCL_SPAGHETTI)
        for index in np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] < min_pixels) + 1:
            x, y, w, h, area = stats[index]
            edges = (x == 0, y == 0, x + w == region.shape[1], y + h == region.shape[0])
            if any(edge and inside for edge, inside in zip(edges, inside_frame)):
                continue
            piece = pieces[y:y + h, x:x + w] == index
            box = (slice(rows.start + y, rows.start + y + h), slice(cols.start + x, cols.start + x + w))
            found.append((area, box, piece))
            owners[box][piece] = len(found)
    return found, owners


def _merge(labels: np.ndarray, box, piece: np.ndarray, owners: np.ndarray, keep: np.ndarray | None) -> set:
    """Give ``piece`` (a mask in ``box``) the level most common just outside it, in place. If every pixel of that
    level beside it belongs to other small pieces (so the merged piece may still be small), their numbers in
    ``owners``; else nothing."""
    (rows, cols), (height, width) = box, labels.shape
    grown = (slice(max(0, rows.start - 1), min(height, rows.stop + 1)), slice(max(0, cols.start - 1), min(width, cols.stop + 1)))
    inner = (slice(rows.start - grown[0].start, rows.stop - grown[0].start),
             slice(cols.start - grown[1].start, cols.stop - grown[1].start))
    inside = np.zeros((grown[0].stop - grown[0].start, grown[1].stop - grown[1].start), np.uint8)
    inside[inner] = piece
    ring = cv2.dilate(inside, _CROSS).astype(bool) & ~inside.astype(bool)
    if keep is not None and not keep[grown][ring].all():
        ring &= ~keep[grown]
    around = labels[grown][ring]
    if not around.size:
        return set()
    level = np.bincount(around).argmax()
    labels[box][piece] = level
    beside = owners[grown][ring][around == level]
    return set(beside.tolist()) if beside.all() else set()


_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
