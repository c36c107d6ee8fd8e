"""Cartoon: flat broad areas of colour in a few tones, with bold clean outlines, as in a comic or a cel.

Written from Winnemöller, Olsen and Gooch, "Real-time video abstraction" (2006), and Winnemöller,
Kyprianidis and Olsen, "XDoG" (2012):

* **Abstraction**: an edge-preserving smoothing (the domain-transform recursive filter, twice:
  wide and loose, then narrower and tighter) flattens each object into one colour while its
  borders stay sharp.
* **Cel tones**: the luminance of the abstraction, blurred a little so a band border is a smooth
  curve and not a jagged fringe, is soft-quantised into ``bands`` tones (Winnemöller's tanh
  staircase; the colour is scaled to match, so the hue stays). A median then rounds off islands
  of a band smaller than a few pixels.
* **Outlines**: a difference of Gaussians of a lightly abstracted luminance, smoothed along the
  edges' direction (a cheap flow-guided DoG, after Kang et al.) so a line runs on instead of
  breaking into dashes, soft-thresholded (XDoG); every stroke shorter than ``min_line`` is
  dropped, so fur and grain give no speckle of dots.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param
from ..marks.common import edge_tangent, enlarge, gaussian, line_blur, luma, shrink, wide_gaussian
from .registry import register


@register(
    "cartoon",
    label="Cartoon",
    help="Flat broad areas in a few tones with bold clean outlines, like a comic.",
    crops=True,
    params=[
        Param("smoothing", "float", 30.0, "extent of the colour flattening", min=1.0, max=400.0, length=True, mark=True),
        Param("bands", "int", 4, "number of tones from dark to light", min=2, max=32),
        Param("line_width", "float", 2.4, "width of the outlines", min=0.5, max=20.0, length=True, mark=True),
        Param("line_contrast", "float", 0.006, "how much darker than its surroundings an edge must be to get an outline",
              min=0.001, max=0.5),
        Param("min_line", "float", 14.0, "the shortest outline kept (shorter marks are dropped)", min=0.0, max=200.0, length=True, mark=True),
        Param("saturation", "float", 1.3, "colour strength of the flat areas (1 keeps the photo's)", min=0.0, max=3.0),
    ],
)
def cartoon(rgb: np.ndarray, *, smoothing: float, bands: int, line_width: float, line_contrast: float, min_line: float,
            saturation: float) -> np.ndarray:
    """Flat cel tones of an edge-preserving abstraction under dark XDoG outlines: the look of a comic, its colours the photo's."""
    light = abstraction(rgb, 2.5 * line_width, 0.15)
    flat = abstraction(light, smoothing, 0.3)
    ink = outlines(luma(light), line_width, line_contrast, min_line)
    gain, offset = cel_tones(flat, bands, line_width, saturation)
    paint = 1.0 - ink
    out = cv2.multiply(flat, cv2.merge([gain * paint] * 3))  # OpenCV: 2× numpy's broadcasting over the channels
    return cv2.add(out, cv2.merge([offset * paint] * 3), dst=out)


def abstraction(rgb: np.ndarray, extent: float, merge: float) -> np.ndarray:
    """Two passes of the domain-transform recursive filter: regions flattened, their borders kept."""
    return cv2.ximgproc.dtFilter(rgb, rgb, float(max(extent, 0.5)), float(merge), mode=cv2.ximgproc.DTF_RF, numIters=2)


#: Steepness of the tone step (tanh slope per band). At 7 a band is two thirds flat and eases into
#: the next over the remaining third, so a smooth sky gets broad flat bands but no hard contour.
CEL_SHARPNESS = 7.0


def cel_tones(flat: np.ndarray, bands: int, line_width: float, saturation: float) -> tuple[np.ndarray, np.ndarray]:
    """The cel colours as ``flat · gain + offset``: luminance soft-snapped to ``bands`` tones, chroma × ``saturation``.

    Snapping scales the colour with the luminance (the hue is kept); saturation pushes it away from
    its grey. The gain is capped where it would push a channel past 1: a bright sky keeps its hue
    instead of burning out to a white blotch. Before snapping, the luminance is blurred by
    ``line_width`` so band borders are smooth curves; after it, a median removes islands of a band.
    """
    grey = luma(flat)
    step = 1.0 / bands
    smooth = wide_gaussian(grey, line_width)
    nearest = (np.floor(smooth / step) + 0.5) * step
    snapped = nearest + (0.5 * step / np.tanh(0.5 * CEL_SHARPNESS)) * np.tanh((CEL_SHARPNESS / step) * (smooth - nearest))
    gain = islands_removed(snapped, line_width) / np.maximum(grey, 1e-3)
    brightest = cv2.max(cv2.max(flat[..., 0], flat[..., 1]), flat[..., 2])
    scale, offset = saturation * gain, (1.0 - saturation) * gain * grey
    cap = np.minimum(1.0, 1.0 / np.maximum(scale * brightest + offset, 1e-3))
    return scale * cap, offset * cap


def islands_removed(tone: np.ndarray, line_width: float) -> np.ndarray:
    """A 5×5 median in 8 bits, on a copy shrunk so that it spans about 3 ``line_width`` px."""
    factor = max(1.0, 1.5 * line_width / 2.0)
    quantised = np.clip(shrink(tone, factor) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return enlarge(cv2.medianBlur(quantised, 5).astype(np.float32) * np.float32(1 / 255), tone.shape)


#: Steepness of the outlines' soft threshold (XDoG's φ, per unit of luminance).
LINE_SHARPNESS = 40.0
#: A stroke is drawn down to this fraction of ``line_contrast`` where it continues one that
#: reaches the full contrast somewhere (hysteresis, as in Canny's edges): lines run on, no new dots.
HYSTERESIS = 0.5


def outlines(grey: np.ndarray, width: float, contrast: float, min_length: float) -> np.ndarray:
    """Outline ink in [0, 1]: the dark side of ``grey``'s edges at scale ``width``, as clean strokes.

    The difference of Gaussians is as smooth as its narrower Gaussian: on a large image it is
    computed where ``width`` is 2 px and enlarged (the threshold then draws crisp lines at full size).
    """
    factor = width / 2.0 if width > 3.0 and min(grey.shape) / (width / 2.0) >= 16 else 1.0
    small, w = shrink(grey, factor), width / factor
    dog = gaussian(small, w) - gaussian(small, 1.6 * w)
    dog = enlarge(along_edges(dog, edge_directions(small, w), max(3, int(round(3 * w)) | 1)), grey.shape)
    # A DoG at a scale in proportion to the image is the same at any size: so are the threshold and slope.
    ink = np.clip(np.tanh(LINE_SHARPNESS * (-dog - HYSTERESIS * contrast)), 0.0, 1.0)
    ink = drop_short_strokes(ink, -dog > contrast, min_length)
    return gaussian(ink, 0.35 * width)


def edge_directions(grey: np.ndarray, width: float) -> np.ndarray:
    """The edges' direction per pixel as k × 45° (uint8, k = 0…3), from the structure tensor at half resolution.

    The tensor is smoothed over 2 ``width``: a field that smooth loses nothing at half resolution.
    """
    factor = 2.0 if min(grey.shape) >= 16 else 1.0
    tangent = edge_tangent(shrink(grey, factor), max(1.0, 2.0 * width / factor))
    direction = (np.round(tangent / (np.pi / 4)).astype(np.uint8) % 4)
    return cv2.resize(direction, grey.shape[::-1], interpolation=cv2.INTER_NEAREST)


def along_edges(plane: np.ndarray, direction: np.ndarray, length: int) -> np.ndarray:
    """``plane`` averaged over ``length`` px along the edges (``direction`` k × 45° per pixel)."""
    out = np.empty_like(plane)
    for k in range(4):
        cv2.copyTo(line_blur(plane, length, k), (direction == k).view(np.uint8), out)
    return out


def drop_short_strokes(ink: np.ndarray, seeds: np.ndarray, min_length: float) -> np.ndarray:
    """``ink`` keeping only its strokes that hold a ``seeds`` pixel and span ``min_length`` px or more.

    A stroke is an 8-connected piece of ink over ½ (its bounding box's diagonal is its span); its
    faint fringe (the soft threshold's anti-aliasing, 2 px) goes with it.
    """
    strong = (ink > 0.5).view(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(strong, connectivity=8)
    seeded = np.bincount(labels[seeds & (strong > 0)], minlength=count) > 0
    long_enough = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) >= min_length
    keep = (seeded & long_enough).view(np.uint8)
    keep[0] = 0
    kept = keep[labels]
    fringe = (cv2.dilate(kept, np.ones((5, 5), np.uint8)) > 0) & ~((strong > 0) & (kept == 0))  # not a dropped stroke's pixels
    return ink * fringe
