"""The contours of a pencil drawing: Lu, Xu and Jia's stroke layer, drawn along the edges and a little past their ends."""

from __future__ import annotations

import cv2
import numpy as np

from .common import gaussian, magnitude, shrink, value_noise
from .flow import edge_tangent_flow, hann_weights, line_integral_convolution

#: Width, in px of its working resolution, of a contour drawn there (an edge strength this soft
#: loses nothing at half the resolution of a 1-MP drawing).
CONTOUR_WORK_WIDTH = 0.6
#: A contour's smoothing window along the edge, in contour widths.
CONTOUR_LENGTH = 8.0
#: How much of a contour's edge strength at four times its scale is taken off its own: a soft
#: shading gradient (a cheek) is as strong at both and draws little, a crisp edge draws fully.
SOFT_EDGES = 0.8


def drawn_contours(grey: np.ndarray, outline: float, outline_width: float, rng) -> np.ndarray | None:
    """The contours' strength (:func:`contour_strength` times ``outline``) where they are
    :data:`CONTOUR_WORK_WIDTH` px thin, or None when ``outline`` is 0."""
    if outline <= 0:
        return None
    factor = max(1.0, outline_width / CONTOUR_WORK_WIDTH)
    small = shrink(grey, factor)
    del grey
    return outline * contour_strength(small, outline_width / factor, rng)


def contour_strength(grey: np.ndarray, width: float, rng) -> np.ndarray:
    """Lu et al.'s stroke layer: the edge strength drawn along the edges' own fine flow, a little past their ends.

    The gradient magnitude at the scale of ``width``, less that of soft gradients
    (:data:`SOFT_EDGES`), is smeared along a flow of the same scale
    with a Hann window :data:`CONTOUR_LENGTH` widths long (which carries lines across small gaps
    and past their ends), relative to the strong edges of the photo (its 98th percentile, never below
    a faint edge so a flat photo draws nothing), and modulated by slow pressure noise.
    """
    magnitude = np.maximum(edge_strength(grey, 0.6 * width) - SOFT_EDGES * edge_strength(grey, 2.4 * width), 0.0)
    step = 0.6 * width + 0.5  # the edge strength has no detail finer than about its width
    along_edges = edge_tangent_flow(grey, 2.0 * width, prior=0.01)
    lines = line_integral_convolution(magnitude, along_edges, hann_weights(CONTOUR_LENGTH * width, step), step)
    strong = max(float(np.percentile(lines[::2, ::2], 98)), 0.05)
    pressure = 0.6 + 0.4 * value_noise(grey.shape, 4 * CONTOUR_LENGTH * width, rng)
    return np.clip(lines / strong, 0.0, 1.0) ** 2.5 * pressure


def edge_strength(grey: np.ndarray, sigma: float) -> np.ndarray:
    """Gradient magnitude of ``grey`` blurred by ``sigma``, times sigma: a step edge gives the same at any sigma."""
    smooth = gaussian(grey, sigma)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=1)  # central differences, twice: any size, even 1 px
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=1)
    return magnitude(gx, gy) * np.float32(0.5 * sigma)
