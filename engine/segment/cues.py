"""What a region is, read from the photo itself: colour, texture and structure cues for choosing a medium.

Zeng et al. ("From image parsing to painterly rendering", 2009) parse a photo into sky, vegetation,
buildings, skin … with a trained parser and give each its own brushes. No trained model is used here:
each cue is a measurement of the image, at a working size of about :data:`WORK_PIXELS` pixels (a
region's kind is a property of areas, not of pixels) and smoothed over a window of
:data:`WINDOW` of the picture's diagonal.

- ``texture``: fine detail energy (the two finest octaves), in luma units.
- ``density``: how evenly the finest octave's detail is spread over the window, mean |d| / rms d: about 0.8 (√(2/π),
  Gaussian detail) where many small marks carry it (fur, leaves, gravel), lower where a few strong edges do
  (a spoon's or a chrome part's highlights, the folds of cloth, a cup's outline).
- ``highlights``: the share of the window on small highlights, pixels near white and far brighter than around them:
  a spoon's, chrome's or a glossy surface's (specular) reflections; fur and leaves have almost none.
- ``coherence``: how much the gradients in the window share one orientation, 0 (every direction,
  foliage, fur, gravel) … 1 (parallel edges, a façade's courses, a striped shirt).
- ``lines``: how much of the window lies on long straight segments (OpenCV's line segment detector),
  the mark of built things; ``squareness``: how far those keep to directions at right angles.
- ``blue``, ``green``, ``chroma``, ``lightness``: CIELAB b* (negative is blue), a* (negative is green), chroma and L*,
  windowed.
- ``skin``: the share of skin-coloured pixels (log-opponent hue and saturation, :mod:`..face.skin`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..face.skin import hue_saturation, log_opponent
from ..io.images import check_image
from ..marks.common import luma
from ..marks.flow import half_gap

#: Cues are measured on the photo shrunk to about this many pixels (never enlarged).
WORK_PIXELS = 160_000
#: The window cues are averaged over, as a fraction of the picture's diagonal.
WINDOW = 0.025
#: A straight segment counts as a line of a built thing from this fraction of the picture's diagonal.
LINE_LENGTH = 0.06
#: Skin's log-opponent hue range (degrees) and saturation range: :func:`..face.skin.skin_mask`'s prior.
SKIN_HUE = (110.0, 170.0)
SKIN_SATURATION = (8.0, 80.0)
#: A highlight is brighter than HIGHLIGHT (luma) and than its surroundings (a Gaussian of HIGHLIGHT_SIGMA working
#: pixels) by HIGHLIGHT_RISE.
HIGHLIGHT = 0.8
HIGHLIGHT_RISE = 0.12
HIGHLIGHT_SIGMA = 3.0


@dataclass(frozen=True)
class Cues:
    """The cue maps, float32 at the working size ``shape``, each already smoothed over the window."""

    texture: np.ndarray
    density: np.ndarray
    highlights: np.ndarray
    coherence: np.ndarray
    lines: np.ndarray
    squareness: np.ndarray
    blue: np.ndarray
    green: np.ndarray
    chroma: np.ndarray
    lightness: np.ndarray
    skin: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.texture.shape


def work_image(rgb: np.ndarray) -> np.ndarray:
    """``rgb`` shrunk (area average) to about :data:`WORK_PIXELS` pixels; a smaller photo as it is."""
    check_image(rgb, "region cues")
    h, w = rgb.shape[:2]
    factor = math.sqrt(WORK_PIXELS / (h * w))
    if factor >= 1.0:
        return np.ascontiguousarray(rgb, np.float32)
    size = (max(8, round(w * factor)), max(8, round(h * factor)))
    return cv2.resize(np.asarray(rgb, np.float32), size, interpolation=cv2.INTER_AREA)


def window_radius(shape: tuple[int, int]) -> int:
    """The smoothing window's radius in pixels of an image of ``shape``."""
    return max(2, round(WINDOW * math.hypot(*shape)))


def smooth(plane: np.ndarray, radius: int) -> np.ndarray:
    """A box mean twice over (close to a Gaussian of σ ≈ 0.8 ``radius``), cost independent of the radius."""
    size = (2 * radius + 1, 2 * radius + 1)
    once = cv2.blur(plane, size, borderType=cv2.BORDER_REFLECT)
    return cv2.blur(once, size, borderType=cv2.BORDER_REFLECT)


def fine_texture(grey: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """(texture, density), windowed: |grey − blur| over the two finest octaves, the energy of marks a medium would
    have to render; and mean |d| / rms d of the finest octave's detail d, how evenly the marks spread."""
    blurred = cv2.GaussianBlur(grey, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT)
    coarser = cv2.GaussianBlur(blurred, (0, 0), 2.0, borderType=cv2.BORDER_REFLECT)
    finest = grey - blurred
    spread = smooth(np.abs(finest), radius)
    rms = np.sqrt(np.maximum(smooth(finest * finest, radius), 0.0))
    texture = spread + smooth(np.abs(blurred - coarser), radius)
    return texture, spread / (rms + 1e-4)


def highlights(grey: np.ndarray, radius: int) -> np.ndarray:
    """The share of each window on small highlights (see :data:`HIGHLIGHT`)."""
    around = cv2.GaussianBlur(grey, (0, 0), HIGHLIGHT_SIGMA, borderType=cv2.BORDER_REFLECT)
    return smooth(((grey > HIGHLIGHT) & (grey - around > HIGHLIGHT_RISE)).astype(np.float32), radius)


def orientation_coherence(grey: np.ndarray, radius: int) -> np.ndarray:
    """|mean of the doubled gradient angle| over the window, weighted by gradient energy: 1 where the window's
    gradients are all parallel, 0 where they point every way (the structure tensor's coherence at window scale)."""
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    xx, yy, xy = smooth(gx * gx, radius), smooth(gy * gy, radius), smooth(gx * gy, radius)
    energy = xx + yy  # a floor of 2 % of the mean energy: a flat area's few noisy gradients give no orientation
    return 2.0 * half_gap(xx, yy, xy) / (energy + 1e-4 + 0.02 * float(energy.mean()))


def straight_lines(grey: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """(cover, squareness): the share of each window on long straight segments (drawn 3 px wide), and how far those
    segments keep to one set of directions at right angles, |mean of e^{4iθ}| over twice the window (a façade's
    verticals and horizontals, a shelf: near 1; the folds of cloth, a cup's outline in short chords: lower)."""
    detector = cv2.createLineSegmentDetector(cv2.LSD_REFINE_NONE)
    segments = detector.detect(np.clip(grey * 255.0, 0, 255).astype(np.uint8))[0]
    drawn = np.zeros((3, *grey.shape), np.float32)
    if segments is not None:
        segments = segments.reshape(-1, 4)
        dx, dy = segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1]
        long = np.hypot(dx, dy) >= LINE_LENGTH * math.hypot(*grey.shape)
        angles = 4.0 * np.arctan2(dy, dx)
        for (x0, y0, x1, y1), cosine, sine in zip(segments[long], np.cos(angles[long]), np.sin(angles[long])):
            ends = (round(x0), round(y0)), (round(x1), round(y1))
            for plane, value in zip(drawn, (1.0, cosine, sine)):
                cv2.line(plane, *ends, float(value), 3)
    cover = smooth(drawn[0], radius)
    wide = [smooth(plane, 2 * radius) for plane in drawn]
    return cover, np.hypot(wide[1], wide[2]) / (wide[0] + 1e-3)


def skin_colour(rgb: np.ndarray) -> np.ndarray:
    """float32 1 where the log-opponent hue and saturation are skin's, else 0."""
    _, rg, by = log_opponent(rgb)
    hue, saturation = hue_saturation(rg, by)
    inside = (hue >= SKIN_HUE[0]) & (hue <= SKIN_HUE[1]) & (saturation >= SKIN_SATURATION[0]) & (saturation <= SKIN_SATURATION[1])
    return inside.astype(np.float32)


def region_cues(rgb: np.ndarray) -> Cues:
    """The cues of float32 H×W×3 sRGB ``rgb`` in [0, 1], at the working size (:func:`work_image`)."""
    small = work_image(rgb)
    radius = window_radius(small.shape[:2])
    grey = luma(small)
    lab = cv2.cvtColor(small, cv2.COLOR_RGB2Lab)
    lines, squareness = straight_lines(grey, radius)
    texture, density = fine_texture(grey, radius)
    return Cues(
        texture=texture,
        density=density,
        highlights=highlights(grey, radius),
        coherence=orientation_coherence(grey, radius),
        lines=lines,
        squareness=squareness,
        blue=smooth(lab[..., 2], radius),
        green=smooth(lab[..., 1], radius),
        chroma=smooth(np.hypot(lab[..., 1], lab[..., 2]), radius),
        lightness=smooth(lab[..., 0], radius),
        skin=smooth(skin_colour(small), radius),
    )
