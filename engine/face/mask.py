"""The facial-area mask: the skin of each face found, forehead to chin and cheek to cheek.

Per face window: a skin colour model is fitted to the window's centre (the fixed skin rule misses
pale faces and passes orange suits, so the rule only says where to look); skin of that colour ∪ its
20×20 median, inside an elliptical face region tied to the window, modestly dilated, is the initial
guess that GrabCut refines on a crop around the window, with hard background outside the region so
the mask cannot grow down the neck or into the hair; the facial area is the convex hull of what it keeps
(within the region), so the shadowed skin at its edges is not left to the other levels' marks.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from ..segment.detail import detail_map
from ..errors import MixmediaError
from ..params import Param, keywords_of, resolve, scale_lengths
from .detect import FaceWindow, find_faces
from .skin import SkinModel, log_opponent, median_skin, skin_rule

FACE_PARAMS = (
    Param("min_votes", "int", 2, "cascades (of 3) that must agree before a face is declared", min=1, max=3),
    Param("min_hits", "int", 7, "windows a cascade must accept on a face for its vote to count", min=1, max=100),
    Param("min_eyes", "int", 4, "eye windows a face only just over min_hits must show (0: no eye check)", min=0, max=100),
    Param("min_face_area", "float", 0.004, "smallest face searched for, as a fraction of the image area",
          min=0.001, max=0.5),
    Param("scale_step", "float", 1.1, "ratio between successive scales of the face scan", min=1.02, max=1.5),
    Param("skin_hue_min", "float", 110.0, "lowest log-opponent hue (degrees) of the skin prior", min=-180.0, max=180.0),
    Param("skin_hue_max", "float", 170.0, "highest log-opponent hue (degrees) of the skin prior", min=-180.0, max=180.0),
    Param("skin_sat_min", "float", 6.0, "lowest log-opponent saturation of the skin prior", min=0.0, max=300.0),
    Param("skin_sat_max", "float", 130.0, "highest log-opponent saturation of the skin prior", min=0.0, max=300.0),
    Param("skin_texture", "float", 0.35, "highest detail-map value of skin (luma units)", min=0.0, max=3.0),
    Param("median_size", "int", 20, "side of the neighbourhood that must be half skin", min=1, max=200, length=True),
    Param("colour_tolerance", "float", 3.0, "how far (in standard deviations) skin may stray from the face's colour",
          min=0.5, max=10.0),
    Param("dilation", "float", 4.0, "growth of the skin guess before GrabCut refines it", min=0.0, max=100.0,
          length=True),
    Param("grabcut_iterations", "int", 5, "GrabCut iterations (0 keeps the skin guess)", min=0, max=20),
    Param("fallback", "bool", False, "with no face found, return the median skin mask of the whole image"),
)

#: The face inside a cascade window (fractions of the window side): centre and semi-axes of the
#: facial area, measured on the astronaut (forehead below the fringe to chin, cheek to cheek).
FACE_CENTRE = (0.5, 0.62)
FACE_AXES = (0.48, 0.56)
#: Hard background beyond the facial ellipse grown by (sideways, up, down): room for a high
#: forehead, little for the ears and the neck, whose skin has the face's colour.
REGION_GROWTH = (1.12, 1.3, 1.08)
#: The skin colour is sampled inside the facial ellipse shrunk this much (cheeks, nose, mouth).
SAMPLE_GROWTH = (0.55, 0.55, 0.55)
#: GrabCut on the whole image (the no-face fallback) runs on a copy at most this many pixels.
FALLBACK_PIXELS = 200_000
GREY_TOLERANCE = 1.0 / 255.0
#: GrabCut runs on a copy where the face window is at most this many pixels across.
GRABCUT_SIDE = 128


@dataclass(frozen=True)
class _Planes:
    """What every face shares: the uint8 image, its log-opponent chroma, the skin prior."""

    rgb8: np.ndarray
    rg: np.ndarray | None
    by: np.ndarray | None
    prior: np.ndarray | None


def _as_rgb(rgb: np.ndarray) -> tuple[np.ndarray, bool]:
    """The image as float32 H×W×3 and whether it is grey; a user error for anything else."""
    rgb = np.asarray(rgb)
    if rgb.ndim == 2:
        rgb = np.repeat(rgb[..., None], 3, axis=2)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise MixmediaError(f"face mask: expected an H×W×3 or H×W image, got shape {rgb.shape}")
    if min(rgb.shape[:2]) == 0:
        raise MixmediaError(f"face mask: the image is empty (shape {rgb.shape})")
    if not np.issubdtype(rgb.dtype, np.floating):
        raise MixmediaError(f"face mask: expected float values in [0, 1], got {rgb.dtype}")
    rgb = np.clip(np.nan_to_num(rgb.astype(np.float32)), 0.0, 1.0)
    spread = np.ptp(rgb, axis=2).max()
    return rgb, bool(spread <= GREY_TOLERANCE)


def _ellipse(shape, face: FaceWindow, grow: tuple[float, float, float]) -> np.ndarray:
    """The facial ellipse of ``face`` as a bool mask of ``shape``, its semi-axes grown by
    ``grow`` = (sideways, upwards, downwards): an egg, so the neck can be kept out while the forehead is not."""
    out = np.zeros(shape[:2], np.uint8)
    centre = (round(face.x + FACE_CENTRE[0] * face.w), round(face.y + FACE_CENTRE[1] * face.h))
    half_w = max(1, round(grow[0] * FACE_AXES[0] * face.w))
    for (start, end), vertical in (((180, 360), grow[1]), ((0, 180), grow[2])):
        axes = (half_w, max(1, round(vertical * FACE_AXES[1] * face.h)))
        cv2.ellipse(out, centre, axes, 0, start, end, 1, thickness=-1)
    return out.astype(bool)


def _bounds(region: np.ndarray, margin: int) -> tuple[slice, slice]:
    rows, cols = np.nonzero(region)
    h, w = region.shape
    return (slice(max(0, rows.min() - margin), min(h, rows.max() + margin + 1)),
            slice(max(0, cols.min() - margin), min(w, cols.max() + margin + 1)))


def _component_touching(mask: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """The connected parts of ``mask`` that overlap ``seed``, holes filled."""
    from scipy import ndimage

    labels, _ = ndimage.label(mask)
    keep = np.unique(labels[seed & mask])
    return ndimage.binary_fill_holes(np.isin(labels, keep[keep > 0]))


def _disk(radius: float) -> np.ndarray:
    r = max(0, round(radius))
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def _skin_guess(planes: _Planes, crop, region, sample, p) -> np.ndarray:
    """Skin of this face's own colour ∪ its median, in the crop; grey images get the ellipse itself."""
    if planes.rg is None:
        return region
    rg, by = planes.rg[crop], planes.by[crop]
    fit_on = sample & planes.prior[crop]
    if fit_on.sum() < 0.25 * sample.sum():
        fit_on = sample
    model = SkinModel.fit(rg[fit_on], by[fit_on])
    skin = model.distance(rg, by) <= p["colour_tolerance"]
    return (skin | median_skin(skin, p["median_size"])) & region


def _grabcut_reduced(rgb8: np.ndarray, guess, sure, allowed, iterations: int, side: float) -> np.ndarray:
    """GrabCut on a copy scaled so the face is about ``GRABCUT_SIDE`` px across; the result back at full size.

    GrabCut's cost grows with the pixels it labels (it dominates ``face_mask`` at full size, bench/face.py), and the
    face's outline needs no more resolution than this.
    """
    factor = min(1.0, GRABCUT_SIDE / max(side, 1.0))
    if factor == 1.0:
        return _grabcut(rgb8, guess, sure, allowed, iterations)
    h, w = guess.shape
    small = (max(1, round(w * factor)), max(1, round(h * factor)))
    shrink = [cv2.resize(m.astype(np.uint8), small, interpolation=cv2.INTER_NEAREST).astype(bool)
              for m in (guess, sure, allowed)]
    refined = _grabcut(cv2.resize(rgb8, small, interpolation=cv2.INTER_AREA), *shrink, iterations)
    return cv2.resize(refined.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR) >= 0.5


def _grabcut(rgb8: np.ndarray, guess: np.ndarray, sure: np.ndarray, allowed: np.ndarray, iterations: int) -> np.ndarray:
    """GrabCut from ``guess`` (probable foreground), ``sure`` foreground, hard background outside ``allowed``."""
    labels = np.where(allowed, cv2.GC_PR_BGD, cv2.GC_BGD).astype(np.uint8)
    labels[guess & allowed] = cv2.GC_PR_FGD
    labels[sure & allowed] = cv2.GC_FGD
    foreground = (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)
    if iterations == 0 or foreground.all() or not foreground.any():
        return guess & allowed
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(0)  # GrabCut seeds its colour models with k-means on OpenCV's global RNG
    cv2.grabCut(np.ascontiguousarray(rgb8), labels, None, bgd, fgd, iterations, cv2.GC_INIT_WITH_MASK)
    return (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)


def _facial_area(planes: _Planes, face: FaceWindow, p) -> np.ndarray:
    shape = planes.rgb8.shape[:2]
    region_full = _ellipse(shape, face, REGION_GROWTH)
    out = np.zeros(shape, bool)
    if not region_full.any():
        return out
    crop = _bounds(region_full, margin=max(2, face.w // 8))
    region = region_full[crop]
    sample = _ellipse(shape, face, SAMPLE_GROWTH)[crop]
    guess = _skin_guess(planes, crop, region, sample, p)
    guess = _component_touching(guess, sample)
    guess = cv2.dilate(guess.astype(np.uint8), _disk(p["dilation"])).astype(bool) & region
    refined = _grabcut_reduced(planes.rgb8[crop], guess, sample & guess, region, p["grabcut_iterations"], face.w)
    out[crop] = _convex_hull(_component_touching(refined & region, sample)) & region
    return out


def _convex_hull(mask: np.ndarray) -> np.ndarray:
    """The convex hull of ``mask``: a face is convex, and the skin the colour model and GrabCut miss lies in its
    notches (the forehead in the fringe's shadow, a temple beside the hair, under the chin)."""
    points = cv2.findNonZero(mask.view(np.uint8))
    if points is None:
        return mask
    hull = np.zeros(mask.shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(points), 1)
    return hull.view(bool)


def _planes(rgb: np.ndarray, grey: bool, p) -> _Planes:
    rgb8 = (rgb * 255.0 + 0.5).astype(np.uint8)
    if grey:
        return _Planes(rgb8, None, None, None)
    _, rg, by = log_opponent(rgb)
    prior = skin_rule(rg, by, detail_map(rgb, levels=4), hue_min=p["skin_hue_min"], hue_max=p["skin_hue_max"],
                      sat_min=p["skin_sat_min"], sat_max=p["skin_sat_max"], texture_max=p["skin_texture"])
    return _Planes(rgb8, rg, by, prior)


def _prepare(rgb: np.ndarray, values: dict, where: str):
    """Checked image, its planes, the faces in it, and the resolved parameters (lengths in pixels)."""
    image, grey = _as_rgb(rgb)
    p = scale_lengths(FACE_PARAMS, resolve(FACE_PARAMS, values, where), image.shape)
    if grey:
        warnings.warn(f"{where}: the image is grey, so the colour skin model was skipped", stacklevel=3)
    planes = _planes(image, grey, p)
    locations = None if grey else median_skin(planes.prior, p["median_size"])
    faces = find_faces(cv2.cvtColor(planes.rgb8, cv2.COLOR_RGB2GRAY), locations, min_face_area=p["min_face_area"],
                       scale_step=p["scale_step"], min_hits=p["min_hits"], min_votes=p["min_votes"], min_eyes=p["min_eyes"])
    return planes, faces, p


@keywords_of(FACE_PARAMS)
def detect_faces(rgb: np.ndarray, **params) -> list[FaceWindow]:
    """Face windows (x, y, w, h, votes), heaviest cluster first; takes the detection keywords of FACE_PARAMS."""
    return _prepare(rgb, params, "face detection")[1]


@keywords_of(FACE_PARAMS)
def face_masks(rgb: np.ndarray, **params) -> list[np.ndarray]:
    """One bool H×W facial-area mask per face found (``fallback`` has no effect here)."""
    planes, faces, p = _prepare(rgb, params, "face masks")
    return [_facial_area(planes, face, p) for face in faces]


@keywords_of(FACE_PARAMS)
def face_mask(rgb: np.ndarray, **params) -> np.ndarray | None:
    """Union of the facial areas of all faces found, or None when no face is declared.

    With ``fallback=True`` an image without a face gets the paper's fallback instead: the median
    skin mask of the whole image refined by GrabCut (empty for a grey image).
    """
    planes, faces, p = _prepare(rgb, params, "face mask")
    if faces:
        return np.logical_or.reduce([_facial_area(planes, face, p) for face in faces])
    if not p["fallback"]:
        return None
    return _fallback_mask(planes, p)


def _fallback_mask(planes: _Planes, p) -> np.ndarray:
    """Median skin of the whole image, refined by GrabCut on a reduced copy; what fails the skin
    rule is hard background, so the refinement can only trim the median mask."""
    shape = planes.rgb8.shape[:2]
    if planes.prior is None:
        return np.zeros(shape, bool)
    guess = median_skin(planes.prior, p["median_size"])
    if not guess.any():
        return guess
    factor = min(1.0, float(np.sqrt(FALLBACK_PIXELS / guess.size)))
    small = (max(1, round(shape[1] * factor)), max(1, round(shape[0] * factor)))
    rgb8 = cv2.resize(planes.rgb8, small, interpolation=cv2.INTER_AREA)
    guess_small, allowed = (cv2.resize(m.astype(np.uint8), small, interpolation=cv2.INTER_NEAREST).astype(bool)
                            for m in (guess, guess | planes.prior))
    refined = _grabcut(rgb8, guess_small, np.zeros_like(guess_small), allowed, p["grabcut_iterations"])
    return cv2.resize(refined.astype(np.uint8), (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST).astype(bool)
