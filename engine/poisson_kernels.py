"""Compiled loops (numba) of the multigrid membrane solver in :mod:`.poisson_multigrid`.

Every level is a 5-point stencil with per-cell coefficients, stored *padded*: arrays of
(2⌈H/2⌉ + 2) × (2⌈W/2⌉ + 2) cells whose outer ring (and the extra row/column of an odd side) are
zero, so no loop needs a bounds test. ``inv`` is 1/diagonal on the variables and 0 elsewhere (a
cell with inv 0 is not a variable and stays 0); ``east``/``south`` are the couplings of a cell to
its right/lower neighbour. Values are H×W×3 with the channels innermost: the three channels share
one read of the stencil, and a literal channel count lets the compiler unroll that loop (a run-time count
is markedly slower). Loops are branch-free where a mask would make branches unpredictable.
Sums over the image are accumulated in float64.
"""

from __future__ import annotations

import numpy as np

from .compiled import compiled

#: Channels per value array (callers pad the channel axis to a multiple of this).
CHANNELS = 3


def padded_shape(h: int, w: int) -> tuple[int, int]:
    """The padded array shape of an h×w level (odd sides get one more zero row/column)."""
    return 2 * ((h + 1) // 2) + 2, 2 * ((w + 1) // 2) + 2


@compiled
def fine_stencil(omega, inv, east, south, first, last):
    """Rows first..last−1 of the full-resolution stencil of the masked −Δ (Neumann at the frame)
    into padded arrays (every cell of those rows is written; the outer ring must be zero): the
    diagonal counts a pixel's in-frame neighbours, the couplings link pixels of Ω."""
    h, w = omega.shape
    for y in range(first, last):
        for x in range(w):
            inside = omega[y, x]
            inv[y + 1, x + 1] = 1.0 / ((y > 0) + (y < h - 1) + (x > 0) + (x < w - 1)) if inside else 0.0
            east[y + 1, x + 1] = inside and x + 1 < w and omega[y, x + 1]
            south[y + 1, x + 1] = inside and y + 1 < h and omega[y + 1, x]


@compiled
def rhs_from_boundary(base, src, omega, y0, x0, rhs, first, last):
    """Rows first..last−1 of rhs (padded; every cell of those rows is written) = for each pixel of
    Ω the sum of base − src over its in-frame neighbours that are not in Ω, 0 elsewhere: the
    boundary values' share of the right-hand side. Ω is the crop of base and src (H×W×3) whose
    top left corner is (y0, x0): the images are read in place, no crop or difference is made."""
    h, w = omega.shape
    for y in range(first, last):
        for x in range(w):
            for c in range(CHANNELS):
                total = np.float32(0)
                if omega[y, x]:
                    for qy, qx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                        if 0 <= qy < h and 0 <= qx < w and not omega[qy, qx]:
                            total += base[y0 + qy, x0 + qx, c] - src[y0 + qy, x0 + qx, c]
                rhs[y + 1, x + 1, c] = total


@compiled
def compose(base, src, omega, y0, x0, values, out, first, last):
    """Rows first..last−1 of the fused image: out = src + values (padded) on the pixels of Ω (the
    crop of the images at (y0, x0)), base everywhere else."""
    h, w = omega.shape
    for y in range(first, last):
        oy = y - y0
        inside = 0 <= oy < h
        for x in range(base.shape[1]):
            ox = x - x0
            if inside and 0 <= ox < w and omega[oy, ox]:
                for c in range(CHANNELS):
                    out[y, x, c] = src[y, x, c] + values[oy + 1, ox + 1, c]
            else:
                for c in range(CHANNELS):
                    out[y, x, c] = base[y, x, c]


@compiled
def coarsen(inv, east, south, coarse_inv, coarse_east, coarse_south, first, last):
    """Coarse rows first..last−1 of the Galerkin aggregation Pᵀ·A·P over 2×2 blocks (P piecewise
    constant) into the coarse arrays (all rows: 1..padded rows / 2 − 1; every cell is written).

    A block's diagonal is its children's diagonals less twice the couplings inside it; its
    coupling to the next block is the sum of the couplings that cross between them. This keeps
    the capacity of every hole and the connectivity of every sliver.
    """
    for cy in range(first, last):
        for cx in range(1, inv.shape[1] // 2):
            y, x = 2 * cy - 1, 2 * cx - 1
            diagonal = 0.0
            for dy in range(2):
                for dx in range(2):
                    if inv[y + dy, x + dx] > 0:
                        diagonal += 1.0 / inv[y + dy, x + dx]
            diagonal -= 2.0 * (east[y, x] + east[y + 1, x] + south[y, x] + south[y, x + 1])
            coarse_inv[cy, cx] = 1.0 / diagonal if diagonal > 1e-6 else 0.0
            coarse_east[cy, cx] = east[y, x + 1] + east[y + 1, x + 1]
            coarse_south[cy, cx] = south[y + 1, x] + south[y + 1, x + 1]


@compiled
def count_runs(inv, counts, first, last):
    """counts[y] = the number of runs of variables (inv > 0) in row y, for rows first..last−1."""
    for y in range(first, last):
        count = 0
        for x in range(1, inv.shape[1]):
            count += inv[y, x] > 0 and not inv[y, x - 1] > 0
        counts[y] = count


@compiled
def find_runs(inv, row_ptr, runs, first, last):
    """The runs of rows first..last−1: runs[row_ptr[y]:row_ptr[y + 1]] = (first column, one past
    the last) of each run of variables of row y (``row_ptr`` from :func:`count_runs`). The sweeps
    visit only these — a clustering mask leaves about 60 % of its bounding box outside Ω, at every
    level — and do exactly the arithmetic of a sweep over the whole row (the other cells are zero
    and stay zero)."""
    for y in range(first, last):
        n = row_ptr[y]
        for x in range(1, inv.shape[1]):
            if inv[y, x] > 0 and not inv[y, x - 1] > 0:
                runs[n, 0] = x
            if not inv[y, x] > 0 and inv[y, x - 1] > 0:
                runs[n, 1] = x
                n += 1


@compiled
def _relax_row(inv, east, south, values, rhs, row_ptr, runs, y, parity, from_zero):
    """Gauss–Seidel on the variables of row ``y`` whose column has the given parity (neighbours
    taken as 0 if ``from_zero``)."""
    for r in range(row_ptr[y], row_ptr[y + 1]):
        for x in range(runs[r, 0] + ((runs[r, 0] ^ parity) & 1), runs[r, 1], 2):
            scale = inv[y, x]
            e, w, s, n = np.float32(east[y, x]), np.float32(east[y, x - 1]), np.float32(south[y, x]), np.float32(south[y - 1, x])
            for c in range(CHANNELS):
                total = rhs[y, x, c]
                if not from_zero:
                    total += e * values[y, x + 1, c] + w * values[y, x - 1, c] + s * values[y + 1, x, c] + n * values[y - 1, x, c]
                values[y, x, c] = scale * total


@compiled
def _residual_row(inv, east, south, values, rhs, row_ptr, runs, y, coarse_rhs):
    """Adds the residual rhs − A·values of row ``y``'s variables into the 2×2-block sums ``coarse_rhs``."""
    cy = (y + 1) // 2
    for r in range(row_ptr[y], row_ptr[y + 1]):
        for x in range(runs[r, 0], runs[r, 1]):
            cx = (x + 1) // 2
            diagonal = 1.0 / inv[y, x]
            e, w, s, n = np.float32(east[y, x]), np.float32(east[y, x - 1]), np.float32(south[y, x]), np.float32(south[y - 1, x])
            for c in range(CHANNELS):
                coupled = e * values[y, x + 1, c] + w * values[y, x - 1, c] + s * values[y + 1, x, c] + n * values[y - 1, x, c]
                coarse_rhs[cy, cx, c] += (rhs[y, x, c] + coupled) - diagonal * values[y, x, c]


@compiled
def smooth_and_restrict(inv, east, south, values, rhs, row_ptr, runs, coarse_rhs, from_zero, rows):
    """A forward red–black Gauss–Seidel sweep (red, then black one row behind), then the residual
    summed over 2×2 blocks into ``coarse_rhs`` (two rows behind): one pass over the level.

    Red cells have an even sum of padded coordinates; ``from_zero`` starts from values = 0
    whatever the array holds. ``rows`` = (first, last) rows of the red relaxation, of the black
    one and of the residual: all rows (1, H) for the whole pass, or a part of it (see
    :func:`band_schedule`); the coarse rows the residual rows sum into are zeroed first.
    """
    red_first, red_last, black_first, black_last, residual_first, residual_last = rows
    for cy in range((residual_first + 1) // 2, (residual_last + 1) // 2 + 1):
        coarse_rhs[cy] = 0
    for y in range(min(red_first, black_first + 1, residual_first + 2), max(red_last, black_last + 1, residual_last + 2) + 1):
        if red_first <= y <= red_last:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y, y % 2, from_zero)
        if black_first <= y - 1 <= black_last:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y - 1, y % 2, False)
        if residual_first <= y - 2 <= residual_last:
            _residual_row(inv, east, south, values, rhs, row_ptr, runs, y - 2, coarse_rhs)


@compiled
def correct_and_smooth(inv, east, south, values, rhs, row_ptr, runs, coarse_values, gain, rows):
    """values += gain · P·coarse_values (each coarse value on its 2×2 block, variables only), then
    a backward sweep (black, then red one row behind): the mirror image of :func:`smooth_and_restrict`.
    ``rows`` = (first, last) rows of the correction, of the black and of the red relaxation.
    Returns the largest correction added (an estimate of the error the cycle removed)."""
    correct_first, correct_last, black_first, black_last, red_first, red_last = rows
    largest = np.float32(0)
    scale = np.float64(gain)
    for y in range(min(correct_first, black_first + 1, red_first + 2), max(correct_last, black_last + 1, red_last + 2) + 1):
        if correct_first <= y <= correct_last:
            cy = (y + 1) // 2
            for r in range(row_ptr[y], row_ptr[y + 1]):
                for x in range(runs[r, 0], runs[r, 1]):
                    for c in range(CHANNELS):
                        correction = scale * coarse_values[cy, (x + 1) // 2, c]
                        values[y, x, c] += correction
                        largest = max(largest, abs(correction))
        if black_first <= y - 1 <= black_last:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y - 1, y % 2, False)
        if red_first <= y - 2 <= red_last:
            _relax_row(inv, east, south, values, rhs, row_ptr, runs, y - 2, y % 2, False)
    return largest


def whole_pass(last):
    """The ``rows`` of a pass over all rows 1..last of a level, in one piece."""
    return (1, last) * 3


def band_schedule(last, split):
    """A pass split at the even row ``split`` (4 ≤ split ≤ last − 3) into parts that two threads
    run at once with the same result, bit for bit, as the whole pass: (before, upper, lower,
    after) rows, for :func:`smooth_and_restrict` and for :func:`correct_and_smooth`.

    Red–black ordering makes that possible: a colour's relaxations do not depend on each other,
    so only the rows either side of the split need an order. Done first (alone): the relaxations
    there that both bands read; last (alone): the residual rows that read both bands. The two
    bands then write disjoint cells and coarse rows and read none the other writes.
    """
    m, none = split, (1 << 40, -(1 << 40))
    smooth = (
        (m - 1, m) + none + none,
        (1, m - 2, 1, m - 1, 1, m - 2),
        (m + 1, last, m, last, m + 1, last),
        none + none + (m - 1, m),
    )
    correct = (
        (m - 2, m + 1, m - 1, m) + none,
        (1, m - 3, 1, m - 2, 1, m - 1),
        (m + 2, last, m + 1, last, m, last),
        None,
    )
    return smooth, correct


@compiled
def restrict_sum(rhs, row_ptr, runs, coarse_rhs, first, last):
    """Coarse rows first..last−1 of coarse_rhs (overwritten) = the sums of ``rhs`` (non-zero on
    variables only) over 2×2 blocks: Pᵀ·rhs, the right-hand side of the same problem on the next level."""
    for cy in range(first, last):
        coarse_rhs[cy] = 0
        for y in (2 * cy - 1, 2 * cy):
            for r in range(row_ptr[y], row_ptr[y + 1]):
                for x in range(runs[r, 0], runs[r, 1]):
                    for c in range(CHANNELS):
                        coarse_rhs[cy, (x + 1) // 2, c] += rhs[y, x, c]


@compiled
def prolong(inv, values, coarse_values, first, last):
    """Rows first..last−1 of values = P·coarse_values (each coarse value on its 2×2 block) on the
    variables and 0 on the other cells: every cell of those rows is written."""
    for y in range(first, last):
        for x in range(1, inv.shape[1] - 1):
            active = inv[y, x] > 0
            for c in range(CHANNELS):
                values[y, x, c] = coarse_values[(y + 1) // 2, (x + 1) // 2, c] if active else 0.0


@compiled
def mean_square(values, row_ptr, runs):
    """The mean of values² over the variables and channels (0 if there are none)."""
    total, count = 0.0, 0
    for y in range(row_ptr.shape[0] - 1):
        for r in range(row_ptr[y], row_ptr[y + 1]):
            for x in range(runs[r, 0], runs[r, 1]):
                for c in range(CHANNELS):
                    total += values[y, x, c] * values[y, x, c]
                count += CHANNELS
    return total / max(count, 1)
