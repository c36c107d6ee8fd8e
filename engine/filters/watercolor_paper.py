"""The textures that vary a watercolour wash's pigment density: the paper's grain, the flow, the wet edges.

Each is a zero-mean (grain, flow) or non-negative (edges) H×W float32 plane, added to the pigment
density's excess ``d − 1`` of Bousseau's darkening model (see :mod:`.watercolor`).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..marks.common import gaussian, luma, shrink, enlarge, value_noise

#: How much of the paper's grain still shows in the darkest wash (the lights show all of it).
DARK_GRAIN = 0.35
#: Washes darker than this luminance show the least grain (:data:`DARK_GRAIN`).
FULL_DARK = 0.5


def granulation_showing(washes: np.ndarray) -> np.ndarray:
    """How much the paper's grain and the flow show through each wash, in [DARK_GRAIN, 1].

    A dark is many glazes of pigment that fill the paper's tooth, so it granulates less; without
    this the model's lightening, small in absolute terms, is large relative to a dark and the
    grain shows there as light speckle (a night sky, a dark backdrop), not as pigment.
    """
    showing = luma(washes)  # in place from here
    showing *= np.float32(1.0 / FULL_DARK)
    np.minimum(showing, 1.0, out=showing)
    showing *= np.float32(1.0 - DARK_GRAIN)
    showing += np.float32(DARK_GRAIN)
    return showing


#: The paper's tooth is this many grain sizes across (cold-pressed paper: about a millimetre, about 6 px at 1 MP).
TOOTH = 3.0


def paper_relief(shape, grain: float, rng) -> np.ndarray:
    """Zero-mean paper relief in about [−0.5, 0.5]: the tooth (value noise ``TOOTH`` × ``grain`` px across) and a
    coarser mottle; nothing finer than the tooth, so pigment settles in grains, not pixel speckle."""
    tooth = value_noise(shape, TOOTH * grain, rng)  # in place from here
    mottle = value_noise(shape, 3.0 * TOOTH * grain, rng)
    tooth *= 0.65
    mottle *= 0.35
    tooth += mottle
    del mottle
    # pigment settles in the valleys: a skewed relief, most of the paper a little light, the valleys dark
    tooth -= 0.5
    tooth *= 1.2
    np.clip(tooth, -0.5, 0.5, out=tooth)
    return tooth


def flow(shape, wash: float, rng) -> np.ndarray:
    """Zero-mean turbulence: low-frequency value noise at the scale of a few washes."""
    turbulence = value_noise(shape, 4 * wash, rng)
    turbulence += 0.5 * value_noise(shape, 1.5 * wash, rng)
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
