"""A portrait's face carried through a sequence: detected on the first frame, followed along the flow.

Found afresh on every frame, the facial area flickers: the cascade windows, the skin model and
GrabCut each settle a little differently, so the face level's edge jumps by pixels from frame to
frame and the face's filter with it. A :class:`FaceTrack` keeps the face levels of the frame the
face was last detected on (its key frame) and, on every later frame, samples them (nearest) where
each pixel's coordinates, followed back along the flow, land in the key frame. The coordinates are
followed bilinearly and the levels sampled once, so the mask does not drift by a rounding on every
frame. Detection runs again every few frames and wherever the flow under the face is not trusted
(an occluder, a turn of the head).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..temporal.motion import pixel_grid


class FaceTrack:
    """Face levels (uint8 H×W, 0 = no face) carried along a sequence's flow and re-detected now and then.

    Per frame: :meth:`advance` with the flow; then, if :attr:`due`, detect and hand the levels found to
    :meth:`detected` (what it returns is this frame's); otherwise :attr:`levels` are this frame's.

    Detection is due on the first frame, ``every`` frames after the last, and on a frame where more than
    ``max_untrusted`` of the face's pixels have an untrusted flow. A detection that overlaps the carried
    face well (intersection over union at least ``min_overlap``) only corrects the pixels whose flow is
    not trusted, so the face does not jump at every detection; one that does not (the face turned, left
    or appeared; the track drifted) replaces it.
    """

    def __init__(self, every: int = 12, max_untrusted: float = 0.05, min_overlap: float = 0.7):
        self.every, self.max_untrusted, self.min_overlap = every, max_untrusted, min_overlap
        self.levels: np.ndarray | None = None  # this frame's face levels (carried, or as detected)
        self.count = 1  # the face levels' LevelMap count (1 + faces), from the last detection
        self.due = True
        self.detections = 0  # frames detection ran on
        self._key: np.ndarray | None = None  # the levels of the key frame
        self._coords: np.ndarray | None = None  # float32 H×W×2: where each pixel is in the key frame
        self._keep: np.ndarray | None = None  # bool H×W: where this frame's flow is trusted
        self._age = 0  # frames since the key frame

    def advance(self, shape: tuple[int, int], back_flow: np.ndarray | None, keep: np.ndarray | None) -> None:
        """Move on to a frame of ``shape`` (h, w); ``back_flow`` runs from it to the last frame, ``keep`` is where it is
        trusted (none: the first frame, detection is due)."""
        if back_flow is None or self._key is None or self._key.shape != tuple(shape):
            self._key = self.levels = self._keep = None
            self.due = True
            return
        points = pixel_grid(*shape) + back_flow
        self._coords = cv2.remap(self._coords, points, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        self.levels = cv2.remap(self._key, self._coords, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        self._keep = keep
        self._age += 1
        face = self.levels > 0
        untrusted = np.count_nonzero(face & ~keep) / max(1, np.count_nonzero(face))
        self.due = self._age >= self.every or untrusted > self.max_untrusted

    def detected(self, levels: np.ndarray, count: int) -> np.ndarray:
        """This frame's face levels given the ``levels`` (and their LevelMap ``count``) detection found on it."""
        self.detections += 1
        if self.levels is not None and overlap(levels > 0, self.levels > 0) >= self.min_overlap:
            levels = np.where(self._keep, self.levels, levels)
            count = max(count, self.count)
        self.levels, self.count, self._key = levels, count, levels
        self._coords = pixel_grid(*levels.shape).copy()
        self._age, self.due = 0, False
        return levels


def overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two bool masks (1 when both are empty)."""
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 1.0
