"""Compiled loops (numba) of the multigrid membrane solver in :mod:`.poisson`.

Every level is a 5-point stencil with per-cell coefficients, stored *padded*: arrays of
(2⌈H/2⌉ + 2) × (2⌈W/2⌉ + 2) cells whose outer ring (and the extra row/column of an odd side) are
zero, so no loop needs a bounds test. ``inv`` is 1/diagonal on the variables and 0 elsewhere (a
cell with inv 0 is not a variable and stays 0); ``east``/``south`` are the couplings of a cell to
its right/lower neighbour. Values are H×W×3 with the channels innermost: the three channels share
one read of the stencil, and a literal channel count lets the compiler unroll that loop (twice as
fast as a run-time count). Loops are branch-free where a mask would make branches unpredictable.
Sums over the image are accumulated in float64.
"""

from __future__ import annotations

import warnings

import numpy as np
from numba import njit


def _compiled(function):
    """``njit`` with an on-disk cache; without one (no writable cache folder) it compiles on every start."""
    try:
        return njit(cache=True, nogil=True, fastmath=False)(function)
    except RuntimeError as error:  # numba: "cannot cache function …: no locator available"
        warnings.warn(f"mixmedia: numba cannot cache {function.__name__} ({error}); compiling each session")
        return njit(cache=False, nogil=True, fastmath=False)(function)


#: Channels per value array (callers pad the channel axis to a multiple of this).
CHANNELS = 3


def padded_shape(h: int, w: int) -> tuple[int, int]:
    """The padded array shape of an h×w level (odd sides get one more zero row/column)."""
    return 2 * ((h + 1) // 2) + 2, 2 * ((w + 1) // 2) + 2


@_compiled
def fine_problem(outside, omega, inv, east, south, rhs):
    """The full-resolution stencil of the masked −Δ (Neumann at the frame) and its right-hand side.

    ``outside`` (h×w×3) holds the boundary values, ``omega`` (bool h×w) the unknowns; the padded
    outputs must be zero on entry. The diagonal counts the in-frame neighbours; the right-hand side
    is the sum of ``outside`` over the neighbours that are not in Ω.
    """
    h, w = omega.shape
    for y in range(h):
        for x in range(w):
            if not omega[y, x]:
                continue
            degree = 0
            for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                qy, qx = y + dy, x + dx
                if qy < 0 or qy >= h or qx < 0 or qx >= w:
                    continue
                degree += 1
                if not omega[qy, qx]:
                    for c in range(CHANNELS):
                        rhs[y + 1, x + 1, c] += outside[qy, qx, c]
            inv[y + 1, x + 1] = 1.0 / degree
            if x + 1 < w and omega[y, x + 1]:
                east[y + 1, x + 1] = 1.0
            if y + 1 < h and omega[y + 1, x]:
                south[y + 1, x + 1] = 1.0


@_compiled
def coarsen(inv, east, south, coarse_inv, coarse_east, coarse_south):
    """Galerkin aggregation Pᵀ·A·P over 2×2 blocks (P piecewise constant) into the zeroed coarse arrays.

    A block's diagonal is its children's diagonals less twice the couplings inside it; its
    coupling to the next block is the sum of the couplings that cross between them. This keeps
    the capacity of every hole and the connectivity of every sliver.
    """
    for cy in range(1, inv.shape[0] // 2):
        for cx in range(1, inv.shape[1] // 2):
            y, x = 2 * cy - 1, 2 * cx - 1
            diagonal = 0.0
            for dy in range(2):
                for dx in range(2):
                    if inv[y + dy, x + dx] > 0:
                        diagonal += 1.0 / inv[y + dy, x + dx]
            diagonal -= 2.0 * (east[y, x] + east[y + 1, x] + south[y, x] + south[y, x + 1])
            if diagonal > 1e-6:
                coarse_inv[cy, cx] = 1.0 / diagonal
            coarse_east[cy, cx] = east[y, x + 1] + east[y + 1, x + 1]
            coarse_south[cy, cx] = south[y + 1, x] + south[y + 1, x + 1]


@_compiled
def _relax_row(inv, east, south, values, rhs, y, first, from_zero):
    """Gauss–Seidel on every other cell of row ``y`` from column ``first`` (neighbours taken as 0 if ``from_zero``)."""
    for x in range(first, inv.shape[1] - 1, 2):
        scale, e, w, s, n = inv[y, x], east[y, x], east[y, x - 1], south[y, x], south[y - 1, x]
        for c in range(CHANNELS):
            total = rhs[y, x, c]
            if not from_zero:
                total += e * values[y, x + 1, c] + w * values[y, x - 1, c] + s * values[y + 1, x, c] + n * values[y - 1, x, c]
            values[y, x, c] = scale * total


@_compiled
def _residual_row(inv, east, south, values, rhs, y, coarse_rhs):
    """Adds row ``y``'s residual rhs − A·values into the 2×2-block sums ``coarse_rhs``."""
    cy = (y + 1) // 2
    for x in range(1, inv.shape[1] - 1):
        cx = (x + 1) // 2
        active = 1.0 if inv[y, x] > 0 else 0.0
        diagonal = active / (inv[y, x] + 1.0 - active)
        e, w, s, n = east[y, x], east[y, x - 1], south[y, x], south[y - 1, x]
        for c in range(CHANNELS):
            coupled = e * values[y, x + 1, c] + w * values[y, x - 1, c] + s * values[y + 1, x, c] + n * values[y - 1, x, c]
            coarse_rhs[cy, cx, c] += active * (rhs[y, x, c] + coupled) - diagonal * values[y, x, c]


@_compiled
def smooth_and_restrict(inv, east, south, values, rhs, coarse_rhs, from_zero):
    """A forward red–black Gauss–Seidel sweep (red, then black one row behind), then the residual
    summed over 2×2 blocks into ``coarse_rhs`` (two rows behind): one pass over the level.

    Red cells have an even sum of padded coordinates; ``from_zero`` starts from values = 0
    whatever the array holds.
    """
    coarse_rhs[:] = 0
    last = inv.shape[0] - 2
    for y in range(1, last + 3):
        if y <= last:
            _relax_row(inv, east, south, values, rhs, y, 2 - y % 2, from_zero)
        if 1 < y <= last + 1:
            _relax_row(inv, east, south, values, rhs, y - 1, 1 + (y - 1) % 2, False)
        if y > 2:
            _residual_row(inv, east, south, values, rhs, y - 2, coarse_rhs)


@_compiled
def correct_and_smooth(inv, east, south, values, rhs, coarse_values, gain):
    """values += gain · P·coarse_values (each coarse value on its 2×2 block, variables only), then a
    backward sweep (black, then red one row behind): the mirror image of :func:`smooth_and_restrict`."""
    last = inv.shape[0] - 2
    for y in range(1, last + 3):
        if y <= last:
            cy = (y + 1) // 2
            for x in range(1, inv.shape[1] - 1):
                active = gain if inv[y, x] > 0 else 0.0
                for c in range(CHANNELS):
                    values[y, x, c] += active * coarse_values[cy, (x + 1) // 2, c]
        if 1 < y <= last + 1:
            _relax_row(inv, east, south, values, rhs, y - 1, 1 + (y - 1) % 2, False)
        if y > 2:
            _relax_row(inv, east, south, values, rhs, y - 2, 2 - (y - 2) % 2, False)


@_compiled
def apply_dot(inv, east, south, values, out):
    """out = A·values; returns values·out per channel."""
    dots = np.zeros(CHANNELS)
    for y in range(1, inv.shape[0] - 1):
        for x in range(1, inv.shape[1] - 1):
            active = 1.0 if inv[y, x] > 0 else 0.0
            diagonal = active / (inv[y, x] + 1.0 - active)
            e, w, s, n = east[y, x], east[y, x - 1], south[y, x], south[y - 1, x]
            for c in range(CHANNELS):
                coupled = e * values[y, x + 1, c] + w * values[y, x - 1, c] + s * values[y + 1, x, c] + n * values[y - 1, x, c]
                out[y, x, c] = diagonal * values[y, x, c] - active * coupled
                dots[c] += values[y, x, c] * out[y, x, c]
    return dots


@_compiled
def step(solution, residual, direction, image, alpha):
    """solution += α·direction, residual −= α·image (α per channel)."""
    for y in range(solution.shape[0]):
        for x in range(solution.shape[1]):
            for c in range(CHANNELS):
                solution[y, x, c] += alpha[c] * direction[y, x, c]
                residual[y, x, c] -= alpha[c] * image[y, x, c]


@_compiled
def dots_and_max(residual, preconditioned, image):
    """(residual·preconditioned, preconditioned·image) per channel and max |preconditioned|."""
    rz, zq = np.zeros(CHANNELS), np.zeros(CHANNELS)
    largest = np.zeros(CHANNELS, np.float32)
    for y in range(residual.shape[0]):
        for x in range(residual.shape[1]):
            for c in range(CHANNELS):
                z = preconditioned[y, x, c]
                rz[c] += residual[y, x, c] * z
                zq[c] += z * image[y, x, c]
                largest[c] = max(largest[c], abs(z))
    return rz, zq, largest.max()


@_compiled
def new_direction(direction, preconditioned, beta):
    """direction = preconditioned + β·direction (β per channel)."""
    for y in range(direction.shape[0]):
        for x in range(direction.shape[1]):
            for c in range(CHANNELS):
                direction[y, x, c] = preconditioned[y, x, c] + beta[c] * direction[y, x, c]
