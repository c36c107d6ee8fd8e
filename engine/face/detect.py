"""Face detection: a vote of three boosted cascades at skin locations, face points clustered by MDL.

The paper votes Real, Gentle and Modest AdaBoost; OpenCV ships three frontal cascades trained with
three boosting variants (Discrete AdaBoost; Gentle with stumps; Gentle with trees), which are the
offline counterpart. Each cascade scans a pyramid (``scale_step`` apart, no window smaller than
``min_face_area`` of the image) and reports every window it accepts, ungrouped: these *face points*
are kept only where the median skin mask says a face may be, pooled, and clustered with a 2-D
Gaussian mixture whose component count minimises the description length (Rissanen). A cluster is
a face when at least ``min_votes`` cascades each put ``min_hits`` points in it. (OpenCV steps its
window 1–2 px in each scaled image, a finer scan than the paper's 3 px.)

A cluster only just over that bar must also show eyes: OpenCV's eye cascade, run on the upper
part of the window, must accept ``min_eyes`` windows there. Measured (eye windows in the face
window): faces of lfw_subset 9 at the 5th percentile, the astronaut 234; the false faces that
petals, coins and a cat's head give 0–3. A strongly supported face (``STRONG`` × ``min_hits``)
needs no eyes, so sunglasses do not hide a clear face.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from ..errors import MixmediaError
from ..segment.mixture import Mixture, fit_mixture

CASCADES = ("haarcascade_frontalface_default", "haarcascade_frontalface_alt", "haarcascade_frontalface_alt2")
#: The cascades' training window, the smallest face they can see.
WINDOW = 24
#: Most face points given to the mixture fit; more only cost time.
MAX_POINTS = 1500
MAX_COMPONENTS = 8
#: Each tier of the scan runs on a copy where its smallest face is this many pixels across.
SCAN_SIDE = 64
EYE_CASCADE = "haarcascade_eye"
#: A face with this many times ``min_hits`` from its ``min_votes`` cascades needs no eye check.
STRONG = 3
#: The eye check looks at the window's top (this fraction of its side) scaled to EYE_SCAN_SIDE px wide.
EYE_BAND = 0.62
EYE_SCAN_SIDE = 120


@dataclass(frozen=True)
class FaceWindow:
    """A face: its square window in pixels and how many cascades voted for it."""

    x: int
    y: int
    w: int
    h: int
    votes: int

    @property
    def centre(self) -> tuple[float, float]:
        return self.x + self.w / 2, self.y + self.h / 2

    def contains(self, point: tuple[float, float]) -> bool:
        px, py = point
        return self.x <= px < self.x + self.w and self.y <= py < self.y + self.h


#: OpenCV does not promise that one classifier may scan on two threads at once (Blender's worker
#: and its own thread can both detect faces), so every scan holds this lock.
_SCAN_LOCK = threading.Lock()


@lru_cache(maxsize=None)
def _cascade(name: str) -> cv2.CascadeClassifier:
    path = f"{cv2.data.haarcascades}{name}.xml"
    cascade = cv2.CascadeClassifier(path)
    if cascade.empty():
        raise MixmediaError(f"face detection: OpenCV's cascade {path} could not be loaded")
    return cascade


def _cascades() -> tuple[cv2.CascadeClassifier, ...]:
    return tuple(_cascade(name) for name in CASCADES)


def eye_windows(grey: np.ndarray, face: "FaceWindow") -> int:
    """How many windows the eye cascade accepts in the top of ``face`` (ungrouped)."""
    top = grey[max(0, face.y): face.y + round(EYE_BAND * face.h), max(0, face.x): face.x + face.w]
    if min(top.shape) < 2:
        return 0
    scale = EYE_SCAN_SIDE / top.shape[1]
    top = cv2.resize(top, (EYE_SCAN_SIDE, max(1, round(top.shape[0] * scale))), interpolation=cv2.INTER_LINEAR)
    with _SCAN_LOCK:
        found = _cascade(EYE_CASCADE).detectMultiScale(top, scaleFactor=1.1, minNeighbors=0, minSize=(18, 18), maxSize=(60, 60))
    return len(found)


def smallest_face(shape: tuple[int, ...], min_face_area: float) -> int:
    """Side in pixels of the smallest face searched for: ``min_face_area`` of the image, at least 24."""
    return max(WINDOW, int(math.sqrt(min_face_area * shape[0] * shape[1])))


def face_points(grey: np.ndarray, locations: np.ndarray | None, min_side: int, scale_step: float,
                max_side: int | None = None):
    """Every window each cascade accepts, ``min_side`` to ``max_side`` px (None: no limit), whose centre lies on
    ``locations`` (None: anywhere).

    Returns (windows N×4 as x, y, w, h, each cascade's sorted; cascade index per window), the same on every run.
    """
    windows, voters = [], []
    largest = (0, 0) if max_side is None else (max_side, max_side)
    for index, cascade in enumerate(_cascades()):
        with _SCAN_LOCK:
            found = cascade.detectMultiScale(grey, scaleFactor=scale_step, minNeighbors=0, minSize=(min_side, min_side),
                                             maxSize=largest)
        found = np.asarray(found, dtype=np.int64).reshape(-1, 4)
        found = found[np.lexsort(found.T[::-1])]  # OpenCV's threads return the windows in any order: one order, by x, y, w, h
        if locations is not None and len(found):
            cx = np.clip(found[:, 0] + found[:, 2] // 2, 0, grey.shape[1] - 1)
            cy = np.clip(found[:, 1] + found[:, 3] // 2, 0, grey.shape[0] - 1)
            found = found[locations[cy, cx]]
        windows.append(found)
        voters.append(np.full(len(found), index))
    return np.concatenate(windows), np.concatenate(voters)


def description_length(mixture: Mixture, points: np.ndarray) -> float:
    """Rissanen's MDL of a 2-D full-covariance mixture: −log L + ½ (6n − 1) log(2M)."""
    n, m = mixture.n_components, len(points)
    return -mixture.score(points) * m + 0.5 * (6 * n - 1) * math.log(2 * m)


def cluster_points(points: np.ndarray, max_components: int) -> np.ndarray:
    """Component label of every point, from the mixture with the smallest description length.

    Component counts are tried upwards and the search stops at the first that does not shorten
    the description: MDL over the count is unimodal in practice.
    """
    best, best_mdl = None, math.inf
    for n in range(1, min(max_components, len(points)) + 1):
        mixture = fit_mixture(points, n, reg_covar=1.0, seed=0)
        mdl = description_length(mixture, points)
        if mdl >= best_mdl:
            break
        best, best_mdl = mixture, mdl
    return best.predict(points)


def _subsample(count: int) -> np.ndarray:
    if count <= MAX_POINTS:
        return np.arange(count)
    return np.random.default_rng(0).choice(count, MAX_POINTS, replace=False)


def vote_faces(windows: np.ndarray, voters: np.ndarray, min_hits: int, min_votes: int,
               eyes=lambda face: 0, min_eyes: int = 0) -> list[FaceWindow]:
    """Cluster the face points; one window per supported cluster, heaviest first, no two on one face. A cluster's
    votes count only its points that lie on its window (the few points of a page of text make one loose cluster).
    ``eyes(face)`` counts the eye windows of a weakly supported cluster, which needs ``min_eyes``."""
    keep = _subsample(len(windows))
    windows, voters = windows[keep], voters[keep]
    centres = windows[:, :2] + windows[:, 2:] / 2.0
    distinct = len(np.unique(centres, axis=0))
    labels = cluster_points(centres, min(MAX_COMPONENTS, max(1, distinct // max(1, min_hits))))
    faces = []
    for label in np.argsort(-np.bincount(labels)):
        members = labels == label
        if not members.any():
            continue
        cx, cy = centres[members].mean(axis=0)
        side = float(np.median(windows[members, 2]))
        on_face = members & np.all(np.abs(centres - (cx, cy)) <= side / 2, axis=1)  # a loose cluster's mean is no face
        hits = sorted((np.count_nonzero(voters[on_face] == c) for c in range(len(CASCADES))), reverse=True)
        votes = sum(h >= min_hits for h in hits)
        face = FaceWindow(round(cx - side / 2), round(cy - side / 2), round(side), round(side), votes)
        if votes < min_votes or any(f.contains(face.centre) or face.contains(f.centre) for f in faces):
            continue
        if min_eyes <= 0 or hits[min_votes - 1] >= STRONG * min_hits or eyes(face) >= min_eyes:
            faces.append(face)
    return faces


def find_faces(grey: np.ndarray, locations: np.ndarray | None, *, min_face_area: float, scale_step: float,
               min_hits: int, min_votes: int, min_eyes: int = 0) -> list[FaceWindow]:
    """Faces in a uint8 grey image, searched only at ``locations`` (bool H×W, or None for everywhere).

    Face sizes are scanned in tiers an octave apart (:func:`scan_tiers`), each on a copy reduced so its smallest
    face is ``SCAN_SIDE`` px across: the cascades need no more, a smaller image is scanned at fewer positions and
    scales, and a face is seen at about the same size whatever its size in the image, so it gets about as many
    windows — ``min_hits`` means the same for a small face as for a large one.
    """
    min_side = smallest_face(grey.shape, min_face_area)
    if min(grey.shape) < min_side:
        return []
    found = [_scan(grey, locations, factor, low, high, scale_step) for factor, low, high in scan_tiers(grey.shape, min_side)]
    windows = np.concatenate([w for w, _ in found])
    voters = np.concatenate([v for _, v in found])
    if len(windows) < max(min_hits, 2):
        return []
    return vote_faces(windows, voters, min_hits, min_votes, lambda face: eye_windows(grey, face), min_eyes)


#: Ratio of the largest to the smallest face of one tier of the scan.
TIER = 2.0


def scan_tiers(shape: tuple[int, ...], min_side: int) -> list[tuple[float, int, int | None]]:
    """(reduction, smallest and largest face side in the reduced copy, None: no limit) of each tier of the scan."""
    tiers, side = [], float(min_side)
    while True:
        factor = min(1.0, SCAN_SIDE / side)
        low = max(WINDOW, round(side * factor))
        if side * TIER >= min(shape[:2]):
            return tiers + [(factor, low, None)]
        tiers.append((factor, low, round(side * TIER * factor)))
        side *= TIER


def _scan(grey: np.ndarray, locations: np.ndarray | None, factor: float, low: int, high: int | None, scale_step: float):
    """One tier's face points in the coordinates of ``grey``."""
    if factor < 1.0:
        size = (max(1, round(grey.shape[1] * factor)), max(1, round(grey.shape[0] * factor)))
        grey = cv2.resize(grey, size, interpolation=cv2.INTER_AREA)
        if locations is not None:
            locations = cv2.resize(locations.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST).astype(bool)
    windows, voters = face_points(grey, locations, low, scale_step, high)
    return np.round(windows / factor).astype(np.int64), voters
