"""The textures that vary a watercolour wash's pigment density: the paper's grain, the flow, the wet edges.

Each is a zero-mean (grain, flow) or non-negative (edges) H×W float32 plane, added to the pigment
density's excess ``d − 1`` of Bousseau's darkening model (see :mod:`.watercolor`).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..marks.common import enlarge, gaussian, luma, shrink, value_noise

#: How much of the paper's grain still shows in the darkest wash (the lights show all of it).
DARK_GRAIN = 0.35
#: Washes darker than this luminance show the least grain (:data:`DARK_GRAIN`), lighter ones less towards white.
FULL_DARK = 0.5
#: How much of the grain a wash as light as the paper would show.
PALE_GRAIN = 0.3


def granulation_showing(washes: np.ndarray) -> np.ndarray:
    """How much the paper's grain and the flow show through each wash, in [DARK_GRAIN, 1], most in the middle tones.

    A dark is many glazes of pigment that fill the paper's tooth, so it granulates less; without
    this the model's lightening, small in absolute terms, is large relative to a dark and the
    grain shows there as light speckle (a night sky, a dark backdrop), not as pigment. A pale wash
    has little pigment to settle (:data:`PALE_GRAIN` at white): the paper stays clean, not mottled.
    """
    grey = luma(washes)
    pale = grey - np.float32(FULL_DARK)  # in place from here, the grey last
    pale *= np.float32(1.0 / (1.0 - FULL_DARK))
    np.clip(pale, 0.0, 1.0, out=pale)
    pale *= np.float32(1.0 - PALE_GRAIN)
    showing = np.multiply(grey, np.float32(1.0 / FULL_DARK), out=grey)
    np.minimum(showing, 1.0, out=showing)
    showing *= np.float32(1.0 - DARK_GRAIN)
    showing += np.float32(DARK_GRAIN)
    showing *= np.subtract(1.0, pale, out=pale)
    return showing


#: The paper's tooth: the grains' size, in grain sizes (cold-pressed paper: about half a millimetre: blobs of about 4 px at 1 MP).
TOOTH = 1.0
#: How strongly pigment settles into the tooth, and a coarser, fainter mottle of the paper's felt.
TOOTH_DEPTH, MOTTLE_DEPTH = 0.2, 0.04


def paper_relief(shape, grain: float, rng) -> np.ndarray:
    """Zero-mean paper relief in [−0.5, 0.5]: blurred white noise at the tooth's size and a mottle three times coarser.

    Isotropic noise, not value noise on a grid (whose cells read as a regular pattern of blotches), and
    nothing finer than the tooth, so pigment settles in grains, not pixel speckle.
    """
    relief = _unit_noise(shape, TOOTH * grain, rng)  # in place from here
    relief *= np.float32(TOOTH_DEPTH)
    mottle = _unit_noise(shape, 3.0 * TOOTH * grain, rng)
    mottle *= np.float32(MOTTLE_DEPTH)
    relief += mottle
    del mottle
    return np.clip(relief, -0.5, 0.5, out=relief)


def _unit_noise(shape, sigma: float, rng) -> np.ndarray:
    """White noise blurred by ``sigma`` px (at a reduced resolution beyond 4 px), scaled to a standard deviation of 1."""
    factor = max(1.0, sigma / 4.0)
    small = (max(1, round(shape[0] / factor)), max(1, round(shape[1] / factor)))
    noise = gaussian(rng.standard_normal(small, dtype=np.float32), sigma / factor)
    noise = enlarge(noise, shape)
    noise *= np.float32(1.0 / (float(noise[::3, ::3].std()) + 1e-6))
    return noise


def flow(shape, wash: float, rng) -> np.ndarray:
    """Zero-mean turbulence: low-frequency value noise at the scale of a few washes."""
    turbulence = value_noise(shape, 4 * wash, rng)
    finer = value_noise(shape, 1.5 * wash, rng)
    finer *= 0.5
    turbulence += finer
    turbulence -= 0.75
    return turbulence


#: The value step between two washes that pools a full wet edge.
FULL_EDGE_STEP = 0.12


def wet_edges(washes: np.ndarray, grain: float) -> np.ndarray:
    """The wet edge in [0, 1]: pigment pooled in a thin rim just inside the darker side of each border between washes.

    The border's strength is the step in value across it (the gradient at a grain's scale times that
    scale, so a soft shading gradient pools little and a crisp border fully, :data:`FULL_EDGE_STEP`);
    the rim is where the wash is darker than its surroundings within a few grains.
    """
    factor = max(1.0, grain / 2.0)  # found where the grain is about 2 px, enlarged back
    grey = shrink(luma(washes), factor)
    sigma = max(0.7, grain / factor * 0.5)
    smooth = gaussian(grey, sigma)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=1)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=1)
    step = np.sqrt(gx * gx + gy * gy) * np.float32(2.5 * sigma / FULL_EDGE_STEP)
    darker = gaussian(grey, 2.0 * sigma) - grey  # > 0 on the darker side of a border
    darker *= np.float32(30.0)
    np.clip(darker, 0.0, 1.0, out=darker)
    np.minimum(step, 1.0, out=step)
    step *= darker
    return enlarge(step, washes.shape)
