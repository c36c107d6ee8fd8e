"""Compiled loops (numba) of the multigrid membrane solver in :mod:`.multigrid`.

Every level is a 5-point stencil with per-cell coefficients, stored *padded*: arrays of
(2⌈H/2⌉ + 2) × (2⌈W/2⌉ + 2) cells whose outer ring (and the extra row/column of an odd side) are
zero, so no loop needs a bounds test. ``inv`` is 1/diagonal on the variables and 0 elsewhere (a
cell with inv 0 is not a variable and stays 0); ``east``/``south`` are the couplings of a cell to
its right/lower neighbour. Values are H×W×3 with the channels innermost: the three channels share
one read of the stencil, and a literal channel count lets the compiler unroll that loop (a run-time count
is markedly slower). Loops are branch-free where a mask would make branches unpredictable.
Sums over the image are accumulated in float64.

The finest level is the exception (``fine_*``): it has no arrays but a padded mask of its
variables. Its values are the fused image f itself, relaxed in place in the output image, whose
pixels outside Ω hold the base — the boundary values — and its guidance is the source image g:
its unknown is the correction f − g, its operator the masked 5-point Laplacian, every coupling 1.
"""

from __future__ import annotations

import numpy as np

from ..runtime.compiled import compiled

#: Channels per value array (callers pad the channel axis to a multiple of this).
CHANNELS = 3


def padded_shape(h: int, w: int) -> tuple[int, int]:
    """The padded array shape of an h×w level (odd sides get one more zero row/column)."""
    return 2 * ((h + 1) // 2) + 2, 2 * ((w + 1) // 2) + 2


@compiled
def fine_mask(omega, active, first, last):
    """Rows first..last−1 of Ω copied into the padded mask of the finest level (its variables; the outer ring must be
    False)."""
    for y in range(first, last):
        for x in range(omega.shape[1]):
            active[y + 1, x + 1] = omega[y, x]


@compiled
def start_values(f, g, y0, x0, row_ptr, runs, first, last):
    """Rows first..last−1 of the finest level: f = g on its variables (the correction f − g is zero), f untouched elsewhere."""
    for y in range(first, last):
        for r in range(row_ptr[y], row_ptr[y + 1]):
            for x in range(runs[r, 0], runs[r, 1]):
                for c in range(CHANNELS):
                    f[y0 + y - 1, x0 + x - 1, c] = g[y0 + y - 1, x0 + x - 1, c]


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
def coarsen_mask(active, h, w, coarse_inv, coarse_east, coarse_south, first, last):
    """:func:`coarsen` for the finest level, whose operator follows from its mask ``active`` (padded, of an h×w crop):
    each variable's diagonal is its count of neighbours in the crop (Neumann at the frame: a crop's edge that is not
    the frame holds no variable), and every coupling between two variables is 1."""
    for cy in range(first, last):
        for cx in range(1, active.shape[1] // 2):
            y, x = 2 * cy - 1, 2 * cx - 1
            diagonal = 0.0
            for yy in (y, y + 1):
                for xx in (x, x + 1):
                    if active[yy, xx]:
                        diagonal += (yy > 1) + (yy < h) + (xx > 1) + (xx < w)
            inside = ((active[y, x] and active[y, x + 1]) + (active[y + 1, x] and active[y + 1, x + 1])
                      + (active[y, x] and active[y + 1, x]) + (active[y, x + 1] and active[y + 1, x + 1]))
            diagonal -= 2.0 * inside
            coarse_inv[cy, cx] = 1.0 / diagonal if diagonal > 1e-6 else 0.0
            coarse_east[cy, cx] = (active[y, x + 1] and active[y, x + 2]) + (active[y + 1, x + 1] and active[y + 1, x + 2])
            coarse_south[cy, cx] = (active[y + 1, x] and active[y + 2, x]) + (active[y + 1, x + 1] and active[y + 2, x + 1])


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


#: 1 / the number of a pixel's neighbours in the frame (0–4).
_RECIPROCALS = np.array([0.0, 1.0, 1.0 / 2.0, 1.0 / 3.0, 1.0 / 4.0], np.float32)


@compiled
def _fine_row(f, g, y0, x0, h, w, row_ptr, runs, y, parity, relax, coarse_rhs):
    """Row ``y`` of the finest level, on the correction f − g: with ``relax``, Gauss–Seidel on its variables whose
    column has the given parity (each becomes the mean of its in-frame neighbours': Ω's, or the boundary values
    f = base next to Ω); else their residuals added into the 2×2-block sums ``coarse_rhs``. f and g are the full
    images; the level is their crop at (y0, x0), of h×w pixels. (One function for both: the neighbours' sum written
    once, inline — a kernel called per pixel runs several times slower.)"""
    iy = y0 + y - 1
    up, down = y > 1, y < h
    step = 2 if relax else 1
    for r in range(row_ptr[y], row_ptr[y + 1]):
        begin = runs[r, 0] + ((runs[r, 0] ^ parity) & 1) if relax else runs[r, 0]
        for x in range(begin, runs[r, 1], step):
            ix = x0 + x - 1
            left, right = x > 1, x < w
            count = np.int64(up) + np.int64(down) + np.int64(left) + np.int64(right)
            for c in range(CHANNELS):
                total = np.float32(0)
                if up:
                    total += f[iy - 1, ix, c] - g[iy - 1, ix, c]
                if down:
                    total += f[iy + 1, ix, c] - g[iy + 1, ix, c]
                if left:
                    total += f[iy, ix - 1, c] - g[iy, ix - 1, c]
                if right:
                    total += f[iy, ix + 1, c] - g[iy, ix + 1, c]
                if relax:
                    f[iy, ix, c] = g[iy, ix, c] + _RECIPROCALS[count] * total
                else:
                    coarse_rhs[(y + 1) // 2, (x + 1) // 2, c] += total - np.float32(count) * (f[iy, ix, c] - g[iy, ix, c])


@compiled
def fine_smooth_and_restrict(f, g, y0, x0, h, w, row_ptr, runs, coarse_rhs, rows):
    """:func:`smooth_and_restrict` on the finest level, whose values are the fused image f itself (see
    :func:`_fine_row`): the same sweep, order and ``rows``."""
    red_first, red_last, black_first, black_last, residual_first, residual_last = rows
    for cy in range((residual_first + 1) // 2, (residual_last + 1) // 2 + 1):
        coarse_rhs[cy] = 0
    for y in range(min(red_first, black_first + 1, residual_first + 2), max(red_last, black_last + 1, residual_last + 2) + 1):
        if red_first <= y <= red_last:
            _fine_row(f, g, y0, x0, h, w, row_ptr, runs, y, y % 2, True, coarse_rhs)
        if black_first <= y - 1 <= black_last:
            _fine_row(f, g, y0, x0, h, w, row_ptr, runs, y - 1, y % 2, True, coarse_rhs)
        if residual_first <= y - 2 <= residual_last:
            _fine_row(f, g, y0, x0, h, w, row_ptr, runs, y - 2, 0, False, coarse_rhs)


@compiled
def fine_correct_and_smooth(f, g, y0, x0, h, w, row_ptr, runs, coarse_values, gain, rows):
    """:func:`correct_and_smooth` on the finest level (f += gain · P·coarse_values on Ω, then the backward sweep)."""
    correct_first, correct_last, black_first, black_last, red_first, red_last = rows
    largest = np.float32(0)
    scale = np.float64(gain)
    for y in range(min(correct_first, black_first + 1, red_first + 2), max(correct_last, black_last + 1, red_last + 2) + 1):
        if correct_first <= y <= correct_last:
            cy, iy = (y + 1) // 2, y0 + y - 1
            for r in range(row_ptr[y], row_ptr[y + 1]):
                for x in range(runs[r, 0], runs[r, 1]):
                    for c in range(CHANNELS):
                        correction = scale * coarse_values[cy, (x + 1) // 2, c]
                        f[iy, x0 + x - 1, c] += correction
                        largest = max(largest, abs(correction))
        if black_first <= y - 1 <= black_last:
            _fine_row(f, g, y0, x0, h, w, row_ptr, runs, y - 1, y % 2, True, coarse_values)
        if red_first <= y - 2 <= red_last:
            _fine_row(f, g, y0, x0, h, w, row_ptr, runs, y - 2, y % 2, True, coarse_values)
    return largest


#: The ``rows`` of a part of a pass that does nothing (first > last).
NO_ROWS = (1 << 40, -(1 << 40))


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
    m, none = split, NO_ROWS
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
