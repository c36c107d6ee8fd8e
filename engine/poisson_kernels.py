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
def fine_stencil(omega, inv, east, south):
    """The full-resolution stencil of the masked −Δ (Neumann at the frame) into zeroed padded arrays:
    the diagonal counts a pixel's in-frame neighbours, the couplings link pixels of Ω."""
    h, w = omega.shape
    for y in range(h):
        for x in range(w):
            if omega[y, x]:
                inv[y + 1, x + 1] = 1.0 / ((y > 0) + (y < h - 1) + (x > 0) + (x < w - 1))
                east[y + 1, x + 1] = x + 1 < w and omega[y, x + 1]
                south[y + 1, x + 1] = y + 1 < h and omega[y + 1, x]


@_compiled
def boundary_sum(outside, omega, rhs):
    """rhs (padded, overwritten) = for each pixel of Ω the sum of ``outside`` (h×w×3) over its
    in-frame neighbours that are not in Ω: the boundary values' share of the right-hand side."""
    h, w = omega.shape
    rhs[:] = 0
    for y in range(h):
        for x in range(w):
            if not omega[y, x]:
                continue
            for qy, qx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                if 0 <= qy < h and 0 <= qx < w and not omega[qy, qx]:
                    for c in range(CHANNELS):
                        rhs[y + 1, x + 1, c] += outside[qy, qx, c]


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
def active_runs(inv):
    """The runs of variables (inv > 0) of every row: ``row_ptr`` (rows + 1) indexes ``runs`` (n × 2,
    first and one-past-last column). The sweeps visit only these — a clustering mask leaves
    about 60 % of its bounding box outside Ω, at every level — and do exactly the arithmetic of a
    sweep over the whole row (the other cells are zero and stay zero)."""
    rows, cols = inv.shape
    count = 0
    for y in range(rows):
        for x in range(1, cols):
            if inv[y, x] > 0 and not inv[y, x - 1] > 0:
                count += 1
    row_ptr = np.zeros(rows + 1, np.int64)
    runs = np.zeros((count, 2), np.int64)
    n = 0
    for y in range(rows):
        for x in range(1, cols):
            if inv[y, x] > 0 and not inv[y, x - 1] > 0:
                runs[n, 0] = x
            if not inv[y, x] > 0 and inv[y, x - 1] > 0:
                runs[n, 1] = x
                n += 1
        row_ptr[y + 1] = n
    return row_ptr, runs


@_compiled
def _relax_row(inv, east, south, values, rhs, row_ptr, runs, y, parity, from_zero):
    """Gauss–Seidel on the variables of row ``y`` whose column has the given parity (neighbours
    taken as 0 if ``from_zero``)."""
    for r in range(row_ptr[y], row_ptr[y + 1]):
        for x in range(runs[r, 0] + ((runs[r, 0] ^ parity) & 1), runs[r, 1], 2):
            scale, e, w, s, n = inv[y, x], east[y, x], east[y, x - 1], south[y, x], south[y - 1, x]
            for c in range(CHANNELS):
                total = rhs[y, x, c]
                if not from_zero:
                    total += e * values[y, x + 1, c] + w * values[y, x - 1, c] + s * values[y + 1, x, c] + n * values[y - 1, x, c]
                values[y, x, c] = scale * total


@_compiled
def _residual_row(inv, east, south, values, rhs, row_ptr, runs, y, coarse_rhs):
    """Adds the residual rhs − A·values of row ``y``'s variables into the 2×2-block sums ``coarse_rhs``."""
    cy = (y + 1) // 2
    for r in range(row_ptr[y], row_ptr[y + 1]):
        for x in range(runs[r, 0], runs[r, 1]):
            cx = (x + 1) // 2
            diagonal = 1.0 / inv[y, x]
            e, w, s, n = east[y, x], east[y, x - 1], south[y, x], south[y - 1, x]
            for c in range(CHANNELS):
                coupled = e * values[y, x + 1, c] + w * values[y, x - 1, c] + s * values[y + 1, x, c] + n * values[y - 1, x, c]
                coarse_rhs[cy, cx, c] += (rhs[y, x, c] + coupled) - diagonal * values[y, x, c]


@_compiled
def smooth_and_restrict(inv, east, south, values, rhs, row_ptr, runs, coarse_rhs, from_zero):
    """A forward red–black Gauss–Seidel sweep (red, then black one row behind), then the residual
    summed over 2×2 blocks into ``coarse_rhs`` (two rows behind): one pass over the level.

    Red cells have an even sum of padded coordinates; ``from_zero`` starts from values = 0
    whatever the array holds.
    """
    coarse_rhs[:] = 0
    last = inv.shape[0] - 2
    for y in range(1, last + 3):
        if y <= last:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y, y % 2, from_zero)
        if 1 < y <= last + 1:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y - 1, y % 2, False)
        if y > 2:
            _residual_row(inv, east, south, values, rhs, row_ptr, runs, y - 2, coarse_rhs)


@_compiled
def correct_and_smooth(inv, east, south, values, rhs, row_ptr, runs, coarse_values, gain, replace):
    """values += gain · P·coarse_values (each coarse value on its 2×2 block, variables only) — or
    values = that if ``replace`` (the prolongation of a coarse solution) — then a backward sweep
    (black, then red one row behind): the mirror image of :func:`smooth_and_restrict`.
    Returns the largest correction added (an estimate of the error the cycle removed)."""
    largest = np.float32(0)
    scale = np.float64(gain)
    last = inv.shape[0] - 2
    for y in range(1, last + 3):
        if y <= last:
            cy = (y + 1) // 2
            for r in range(row_ptr[y], row_ptr[y + 1]):
                for x in range(runs[r, 0], runs[r, 1]):
                    for c in range(CHANNELS):
                        correction = scale * coarse_values[cy, (x + 1) // 2, c]
                        values[y, x, c] = correction if replace else values[y, x, c] + correction
                        largest = max(largest, abs(correction))
        if 1 < y <= last + 1:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y - 1, y % 2, False)
        if y > 2:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y - 2, y % 2, False)
    return largest


@_compiled
def restrict_sum(rhs, coarse_rhs):
    """coarse_rhs (overwritten) = the sums of ``rhs`` over 2×2 blocks: Pᵀ·rhs, the right-hand side
    of the same problem on the next level (used by the nested iteration of the fast mode)."""
    coarse_rhs[:] = 0
    for y in range(1, rhs.shape[0] - 1):
        for x in range(1, rhs.shape[1] - 1):
            for c in range(CHANNELS):
                coarse_rhs[(y + 1) // 2, (x + 1) // 2, c] += rhs[y, x, c]
