"""The direction hatching follows: the edge tangent flow where the form gives one, even parallel strokes where it does not.

An illustrator hatches along the form where it is clear (a cheek's curve, a sleeve's folds) and
lays even, parallel strokes at the hand's natural slant where the form is flat or only noise (a
plain wall, the sky, a blurred background). The flow is the minor eigenvector of the structure
tensor at the scale of the strokes (Kang et al.'s coherent lines; Kyprianidis and Döllner's
one-pass form of it); the tensor of a plain edge at the hand's slant is added in proportion to
the tensor's own isotropic part (its minor eigenvalue), so the slant wins exactly where the
direction is not coherent (noise, texture with no orientation, flat paper) and a clear edge
keeps its direction; where the form is flat (a sky's noise, however it happens to be
oriented) the slant wins outright. A weak share of the photo's mean strength is added too, so a flat area
with no gradient at all has a direction.
"""

from __future__ import annotations

import cv2
import numpy as np

from .common import gaussian, wide_gaussian
from .flow import Flow, half_gap, half_trace, tensor_flow

#: The hand's natural slant, degrees anticlockwise on screen.
HAND_SLANT = 45.0
#: The slant's tensor, in units of the local tensor's isotropic part: at 2 it outweighs a tensor with no
#: preferred direction and bends one whose directions differ by less than about 3:1.
INCOHERENT_SLANT = 0.8
#: The slant's tensor, in units of the photo's mean tensor strength (where the photo is flat).
FLAT_SLANT = 0.1
#: The slant's tensor where the form is flat (see :data:`FORM_ENERGY`), in units of the local tensor's isotropic part
#: as well: the noise of a sky or a wall, however oriented by chance, does not steer the strokes (a smooth ramp, all
#: of one direction, still does).
FLAT_OVERRIDE = 4.0


#: The structure tensor's trace (mean squared 3×3 Sobel gradient, 8× the slope per px) of a flat area (a blurred
#: background, a plain wall: a slope of under 0.8 % of the value range per px) and of a form worth cross-hatching
#: (fur, folds, features: 2 % per px).
FLAT_ENERGY, FORM_ENERGY = (8 * 0.008) ** 2, (8 * 0.02) ** 2


def hatching_flow(grey: np.ndarray, sigma: float) -> tuple[Flow, np.ndarray]:
    """The flow of ``grey`` at the scale ``sigma`` px, turned to the hand's slant where it is not coherent, and how much
    form each place has, in [0, 1] (0 flat: a plain wall, a blurred background; 1 a form worth cross-hatching).

    The planes are worked on in place (the same operations, in the same order, as the formulas in the comments): a
    drawing's peak memory is reached here, beside the photo's pencils and tone planes.
    """
    smooth = gaussian(grey, 1.0)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    del smooth
    jxx, jyy, jxy = (wide_gaussian(g, sigma) for g in (gx * gx, gy * gy, gx * gy))
    del gx, gy
    form = jxx + jyy  # the trace, then the form: clip((trace − FLAT_ENERGY) / (FORM_ENERGY − FLAT_ENERGY), 0, 1)
    strength = float(np.mean(form[::2, ::2])) + 1e-6
    form -= FLAT_ENERGY
    form *= np.float32(1.0 / (FORM_ENERGY - FLAT_ENERGY))
    np.clip(form, 0.0, 1.0, out=form)
    isotropic = half_trace(jxx, jyy)
    isotropic -= half_gap(jxx, jyy, jxy)  # the minor eigenvalue
    # slant = (INCOHERENT_SLANT + FLAT_OVERRIDE · (1 − form)) · max(isotropic, 0) + FLAT_SLANT · strength
    slant = np.subtract(1.0, form, dtype=np.float32)
    slant *= FLAT_OVERRIDE
    slant += INCOHERENT_SLANT
    slant *= np.maximum(isotropic, 0.0, out=isotropic)
    del isotropic
    slant += FLAT_SLANT * strength
    theta = np.deg2rad(HAND_SLANT)
    nx, ny = np.sin(theta), np.cos(theta)  # the slanted edge's normal, (x right, y down)
    jxx += slant * (nx * nx)
    jyy += slant * (ny * ny)
    jxy += slant * (nx * ny)
    del slant
    return tensor_flow(jxx, jyy, jxy), form

