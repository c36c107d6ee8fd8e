"""Each region's kind, for choosing its medium: sky and plain walls, skin, foliage and fur, built things, the rest.

The kinds (:data:`KINDS`, in label order) and what decides them, from the cues of :mod:`.cues`:

- ``flat``: little fine texture (a plain wall, a blurred backdrop, still water): washes.
- ``sky``: flat, blue or pale-and-grey, and reaching the top of the frame: a graded wash.
- ``skin``: the faces given (a Face Mask node's), and the flat skin-coloured areas that touch them (neck,
  arms): soft washes that keep the likeness. With no face given, no skin: a warm wall is no one's cheek.
- ``form``: everything with moderate texture that is neither of the next two (objects, drapery): paint.
- ``texture``: fine texture made of many small marks (dense, :class:`.cues.Cues`), not of a few strong edges, whose
  orientations are spread (foliage, fur, gravel): broken strokes. The folds of cloth are as strong but sparse, a
  spoon's or chrome's detail is its highlights: they are ``form``.
- ``structure``: textured and covered by long straight segments at right angles (buildings, masts, shelves): line.

A kind is a property of an area, so the rules run on the windowed cues at the working size; each kind's
share is then smoothed over the window (a majority vote), the winner taken at full size from the
enlarged shares (so region edges are smooth, not the working size's blocks) and the pieces too small to
carry a medium's marks are merged into what surrounds them.

The shares (:func:`kind_shares`) and the choice made from them (:func:`kinds_from_shares`) are apart so that a
sequence can carry both along the flow (:mod:`..temporal.kinds`): cues hovering at a rule's threshold then do
not make a still region flicker, and a region that moves keeps its kind along its motion.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import MixmediaError
from .cues import Cues, region_cues, smooth, window_radius
from .morphology import merge_islands

KINDS = ("flat", "sky", "skin", "form", "texture", "structure")
FLAT, SKY, SKIN, FORM, TEXTURE, STRUCTURE = range(len(KINDS))
#: The label of a pixel with no kind carried from the last frame of a sequence (new to the frame, the flow not trusted).
NOT_CARRIED = 255
#: A share of the majority vote's window, as :func:`kind_shares` holds it (uint8).
WHOLE_SHARE = 255

#: Sky is blue when CIELAB b* is below SKY_BLUE and more blue than green (−b* over SKY_BLUE_OVER_GREEN times −a*: a teal
#: backdrop of leaves is not sky), pale and grey when L* is above SKY_LIGHTNESS with chroma below SKY_CHROMA.
SKY_BLUE = -6.0
SKY_BLUE_OVER_GREEN = 1.5
SKY_LIGHTNESS = 70.0
SKY_CHROMA = 12.0
#: A pale sky is grey or bluish (b* below this), never warm: a cream wall reaching the top of the frame is a wall.
SKY_PALE_BLUE = 1.0
#: The rows (fraction of the height) a sky region must reach into.
SKY_TOP = 0.04
#: The squareness (:func:`.cues.straight_lines`) from which straight lines are built: cloth and crockery have long
#: straight edges too, but in every direction.
SQUARENESS = 0.8
#: Skin-coloured areas touching a face are skin below this fine texture (a neck, an arm; not a knitted collar).
SKIN_TEXTURE = 0.038
#: The coherence above which a textured area is one pattern of parallel marks, not foliage or fur (fur lies in locks
#: that share a direction: it reaches 0.65).
SPREAD_COHERENCE = 0.7
#: The density (:class:`.cues.Cues`) from which fine detail is many small marks (fur, leaves: 0.73–0.8), not a few
#: strong edges (a spoon's highlights 0.58, a saucer's rim 0.36, the folds of a suit 0.65).
DENSE = 0.7
#: Texture this strong is foliage or fur at a lower density too (sunlit leaves beside deep shadow), but not below
#: STRONG_DENSE (a spoon's highlights are as strong).
STRONG_TEXTURE = 0.04
STRONG_DENSE = 0.62
#: From this share of a window on small highlights (:class:`.cues.Cues`), strong fine detail is a specular surface
#: (a spoon, chrome: 2–4 %), not foliage or fur (under 0.1 %).
SPECULAR = 0.008


def kinds_at_work_size(cues: Cues, faces: np.ndarray | None, *, flat_texture: float, rough_texture: float,
                       line_cover: float) -> np.ndarray:
    """uint8 labels (:data:`KINDS`) at the cues' size, by the rules in the module's docstring; ``faces`` bool at that size."""
    flat = cues.texture < flat_texture
    labels = np.full(cues.shape, FORM, np.uint8)
    labels[flat] = FLAT
    built = ~flat & (cues.lines >= line_cover) & (cues.squareness >= SQUARENESS)
    labels[built] = STRUCTURE
    dense = (cues.texture >= rough_texture) & (cues.density >= DENSE)
    marks = dense | ((cues.texture >= STRONG_TEXTURE) & (cues.density >= STRONG_DENSE))
    rough = marks & ~built & (cues.coherence < SPREAD_COHERENCE) & (cues.highlights < SPECULAR)
    labels[rough] = TEXTURE
    pale = (cues.lightness > SKY_LIGHTNESS) & (cues.chroma < SKY_CHROMA) & (cues.blue < SKY_PALE_BLUE)
    blue = (cues.blue < SKY_BLUE) & (-cues.blue > SKY_BLUE_OVER_GREEN * np.maximum(-cues.green, 0.0))
    sky_colour = blue | pale
    labels[_touching(flat & sky_colour & (cues.lines < line_cover), top_rows(cues.shape))] = SKY
    if faces is not None and faces.any():
        skin_like = (cues.skin >= 0.5) & (cues.texture < SKIN_TEXTURE) & ~built
        labels[_touching(skin_like | faces, faces)] = SKIN
    return labels


def top_rows(shape: tuple[int, int]) -> np.ndarray:
    """bool mask of the rows of the frame's top :data:`SKY_TOP`."""
    seed = np.zeros(shape, bool)
    seed[: max(1, round(SKY_TOP * shape[0]))] = True
    return seed


def _touching(mask: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """The 8-connected components of ``mask`` that overlap ``seed``."""
    count, components = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    hit = np.zeros(count, bool)
    hit[np.unique(components[mask & seed])] = True
    hit[0] = False
    return hit[components]


def majority_shares(labels: np.ndarray, shape: tuple[int, int], radius: int) -> np.ndarray:
    """uint8 H×W×len(KINDS) at ``shape``: each kind's share of the window around each pixel (0 … :data:`WHOLE_SHARE`),
    smoothed at the working size and enlarged bilinearly; with ``radius`` 0, the pixel's own kind (enlarged nearest)."""
    shares = np.zeros((*shape, len(KINDS)), np.uint8)
    for kind in np.unique(labels):
        share = (labels == kind).astype(np.float32)
        if radius:
            share = smooth(share, radius)
        if share.shape != shape:
            share = cv2.resize(share, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR if radius else cv2.INTER_NEAREST)
        shares[..., kind] = share * WHOLE_SHARE + 0.5
    return shares


def kind_shares(rgb: np.ndarray, faces: np.ndarray | None = None, *, flat_texture: float = 0.02,
                rough_texture: float = 0.022, line_cover: float = 0.15, smoothing: float = 0.5) -> np.ndarray:
    """uint8 H×W×len(KINDS): each kind's share of the majority vote's window around each pixel of ``rgb``, the kinds
    read by :func:`kinds_at_work_size` (the parameters are :func:`region_kinds`'s)."""
    if faces is not None and faces.shape != rgb.shape[:2]:
        raise MixmediaError(f"region kinds: the faces are {faces.shape[1]}×{faces.shape[0]} but the photo is "
                            f"{rgb.shape[1]}×{rgb.shape[0]}")
    if not 0 <= flat_texture <= rough_texture:
        raise MixmediaError(f"region kinds: flat_texture ({flat_texture}) must lie between 0 and rough_texture ({rough_texture})")
    cues = region_cues(rgb)
    small_faces = None
    if faces is not None:
        small_faces = cv2.resize(faces.astype(np.uint8), (cues.shape[1], cues.shape[0]), interpolation=cv2.INTER_AREA) > 0
    labels = kinds_at_work_size(cues, small_faces, flat_texture=flat_texture, rough_texture=rough_texture, line_cover=line_cover)
    radius = max(1, round(smoothing * window_radius(cues.shape))) if smoothing > 0 else 0
    return majority_shares(labels, rgb.shape[:2], radius)


def kinds_from_shares(shares: np.ndarray, faces: np.ndarray | None = None, min_area: float = 0.004,
                      previous: np.ndarray | None = None, hold: float = 0.0) -> np.ndarray:
    """uint8 H×W kinds: each pixel's largest share (the first kind of a tie), the ``faces`` skin, and the pieces
    smaller than ``min_area`` of the picture merged into what surrounds them (faces excepted). With ``previous`` (the
    last frame's kinds followed to this one, :data:`NOT_CARRIED` where none), a pixel keeps its kind while that kind's
    share is within ``hold`` (a fraction of the window) of the largest."""
    labels = np.argmax(shares, axis=2).astype(np.uint8)
    if previous is not None:
        carried = previous != NOT_CARRIED
        kept = np.take_along_axis(shares, np.where(carried, previous, 0)[..., None], axis=2)[..., 0]
        top = np.take_along_axis(shares, labels[..., None], axis=2)[..., 0]
        stays = carried & (kept.astype(np.int16) + round(hold * WHOLE_SHARE) >= top)
        labels[stays] = previous[stays]
    keep = None
    if faces is not None and faces.any():
        labels[faces] = SKIN
        keep = faces
    return merge_islands(labels, min_area * labels.size, keep=keep)


def region_kinds(rgb: np.ndarray, faces: np.ndarray | None = None, *, flat_texture: float = 0.02,
                 rough_texture: float = 0.022, line_cover: float = 0.15, min_area: float = 0.004,
                 smoothing: float = 0.5) -> np.ndarray:
    """The kind of every pixel of ``rgb``: uint8 H×W labels indexing :data:`KINDS`.

    Parameters
    ----------
    rgb : float32 H×W×3 sRGB in [0, 1]
    faces : bool H×W facial areas (a face detector's), or None: they and the skin touching them are ``skin``
    flat_texture : fine texture (luma units) below which an area is flat
    rough_texture : fine texture above which an area of dense marks with spread orientations is foliage or fur
    line_cover : share of a window on long straight segments from which a textured area is built
    min_area : pieces smaller than this fraction of the picture join the kind around them (faces excepted)
    smoothing : the majority vote's window, in cue windows (0: none)
    """
    shares = kind_shares(rgb, faces, flat_texture=flat_texture, rough_texture=rough_texture, line_cover=line_cover,
                         smoothing=smoothing)
    return kinds_from_shares(shares, faces, min_area)
