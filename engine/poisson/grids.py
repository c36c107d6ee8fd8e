"""The levels of the multigrid hierarchy: a coarse level's Galerkin 2×2-aggregated stencil and its work arrays
(:class:`Level`), the finest level that keeps only a mask and relaxes the output in place (:class:`FineLevel`), and the
direct solve of the coarsest grid (:class:`CoarsestSolver`)."""

from __future__ import annotations

import numpy as np

from . import kernels
from ..runtime.compiled import TWO_BANDS_ROWS, at_once, in_bands, two_threads
from .scratch import SCRATCH


class Grid:
    """What every level of the multigrid has: padded arrays (see :mod:`.kernels`), the runs of its variables,
    and the split of its passes over two threads.

    The arrays are views of flat buffers, which may be bigger: the kernels write every interior
    cell they use and need zeros only outside the interior (the outer ring and the extra row or
    column of an odd side), so :meth:`fit` can re-cut a level for another solve of any size up to
    its capacity by zeroing that border: see :class:`.scratch.Scratch`.
    """

    def __init__(self, depth: int, h: int, w: int, channels: int, arrays: dict[str, tuple[type, int]]):
        self.depth = depth
        cells = np.prod(kernels.padded_shape(h, w))
        self._planes = {name: planes for name, (_, planes) in arrays.items()}
        self._flat = {name: np.zeros(cells * planes, dtype) for name, (dtype, planes) in arrays.items()}
        self._first = next(iter(arrays))
        self.channels = channels
        self.fit(h, w)

    @property
    def capacity(self) -> int:
        return self._flat[self._first].size // self._planes[self._first]

    @property
    def cells(self) -> int:
        """Cells of the grid it is cut for now."""
        return getattr(self, self._first).shape[0] * getattr(self, self._first).shape[1]

    def fits(self, h: int, w: int, channels: int) -> bool:
        return channels == self.channels and np.prod(kernels.padded_shape(h, w)) <= self.capacity

    def fit(self, h: int, w: int) -> None:
        """Cut the arrays for an h×w grid; everything outside its interior is zeroed."""
        self.size = (h, w)
        shape = kernels.padded_shape(h, w)
        cells = shape[0] * shape[1]
        for name, flat in self._flat.items():
            planes = self._planes[name]
            array = flat[: cells * planes].reshape(shape + ((planes,) if planes > 1 else ()))
            array[0] = array[h + 1 :] = 0
            array[:, 0] = array[:, w + 1 :] = 0
            setattr(self, name, array)

    def find_runs(self, variables: np.ndarray) -> None:
        """Index the runs of ``variables`` (> 0: the level's inv, or the finest level's mask) in each row, once the
        stencil is set (see :func:`.kernels.find_runs`), and on a big level split the passes in two bands
        of about equal work for two threads."""
        rows = variables.shape[0]
        counts = np.zeros(rows, np.int64)
        in_bands(kernels.count_runs, 0, rows, variables, counts)
        self.row_ptr = np.concatenate([[0], np.cumsum(counts)])
        self.runs = np.empty((self.row_ptr[-1], 2), np.int64)
        in_bands(kernels.find_runs, 0, rows, variables, self.row_ptr, self.runs)
        self.last = rows - 2
        self.schedule = None
        if self.last >= TWO_BANDS_ROWS and two_threads():
            work_before_row = np.concatenate([[0], np.cumsum(self.runs[:, 1] - self.runs[:, 0])])[self.row_ptr]
            half = int(np.searchsorted(work_before_row, work_before_row[-1] / 2))
            self.schedule = kernels.band_schedule(self.last, min(max(half // 2 * 2, 4), self.last - 4))

    def smooth_and_restrict(self, coarse_rhs: np.ndarray, from_zero: bool) -> None:
        """:func:`.kernels.smooth_and_restrict` over the level, in two bands at once if it is big."""
        run = lambda rows: self._smooth_pass(coarse_rhs, from_zero, rows)  # noqa: E731
        if self.schedule is None:
            run(kernels.whole_pass(self.last))
            return
        before, upper, lower, after = self.schedule[0]
        run(before)
        at_once(lambda: run(upper), lambda: run(lower))
        run(after)

    def correct_and_smooth(self, coarse_values: np.ndarray, gain: np.float32) -> float:
        """:func:`.kernels.correct_and_smooth` over the level, in two bands at once if it is big."""
        run = lambda rows: self._correct_pass(coarse_values, gain, rows)  # noqa: E731
        if self.schedule is None:
            return run(kernels.whole_pass(self.last))
        before, upper, lower, _ = self.schedule[1]
        first = run(before)
        return max(first, *at_once(lambda: run(upper), lambda: run(lower)))


class Level(Grid):
    """A coarse grid of the multigrid: its padded stencil and its values and right-hand side, all float32."""

    def __init__(self, depth: int, h: int, w: int, channels: int):
        scalar, planes = (np.float32, 1), (np.float32, channels)
        super().__init__(depth, h, w, channels, {"inv": scalar, "east": scalar, "south": scalar, "values": planes, "rhs": planes})

    def coarser(self) -> "Level":
        h, w = self.size
        coarse = borrow_level(Level, self.depth + 1, (h + 1) // 2, (w + 1) // 2, self.channels)
        stencils = (self.inv, self.east, self.south, coarse.inv, coarse.east, coarse.south)
        in_bands(kernels.coarsen, 1, self.inv.shape[0] // 2, *stencils)
        coarse.find_runs(coarse.inv)
        return coarse

    def _smooth_pass(self, coarse_rhs, from_zero, rows) -> None:
        kernels.smooth_and_restrict(*self.stencil(), coarse_rhs, from_zero, rows)

    def _correct_pass(self, coarse_values, gain, rows) -> float:
        return kernels.correct_and_smooth(*self.stencil(), coarse_values, gain, rows)

    def stencil(self) -> tuple[np.ndarray, ...]:
        """The arguments every sweep kernel starts with."""
        return self.inv, self.east, self.south, self.values, self.rhs, self.row_ptr, self.runs

    def couplings(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The level's operator on its variables: their flat indices, the diagonal, and the (row, column, value) of
        each coupling, both ways (the padding keeps every neighbour index in range; couplings to non-variables
        are 0)."""
        active = np.flatnonzero(self.inv.ravel() > 0)
        index = -np.ones(self.inv.size, np.int64)
        index[active] = np.arange(active.size)
        rows, cols, values = [], [], []
        for coupling, offset in ((self.east.ravel(), 1), (self.south.ravel(), self.inv.shape[1])):
            linked = active[coupling[active] > 0]
            for p, q in ((index[linked], index[linked + offset]), (index[linked + offset], index[linked])):
                rows.append(p)
                cols.append(q)
                values.append(-coupling[linked].astype(np.float64))
        diagonal = 1.0 / self.inv.ravel()[active].astype(np.float64)
        return active, diagonal, np.concatenate(rows), np.concatenate(cols), np.concatenate(values)


class FineLevel(Grid):
    """The full-resolution grid: only a padded mask of its variables (Ω) of its own. It relaxes the fused image f in
    place in an output image whose pixels outside Ω hold the base, with the guidance g (the source) beside it
    (:meth:`bind`): the finest level's values and right-hand side are those two images, its stencil follows from
    the mask (see the ``fine_*`` kernels of :mod:`.kernels`)."""

    def __init__(self, depth: int, h: int, w: int, channels: int):
        super().__init__(depth, h, w, channels, {"active": (np.bool_, 1)})

    def set_mask(self, omega: np.ndarray) -> None:
        in_bands(kernels.fine_mask, 0, omega.shape[0], omega, self.active)
        self.find_runs(self.active)

    def bind(self, f: np.ndarray, g: np.ndarray, corner: tuple[int, int]) -> None:
        """Solve in ``f`` (H×W×3 float32, the base outside Ω) with the guidance ``g``: Ω is their crop at ``corner``."""
        self.images = (f, g, *corner, *self.size)

    def start(self) -> None:
        """f = g on Ω: the correction from zero."""
        in_bands(kernels.start_values, 1, self.last + 1, *self.images[:4], self.row_ptr, self.runs)

    def restrict_residual(self, coarse_rhs: np.ndarray) -> None:
        """coarse_rhs = the residual summed over 2×2 blocks, with no sweep before it."""
        self._smooth_pass(coarse_rhs, False, kernels.NO_ROWS * 2 + (1, self.last))

    def add(self, coarse_values: np.ndarray) -> None:
        """f += P·coarse_values on Ω, with no sweep after it."""
        self._correct_pass(coarse_values, np.float32(1), (1, self.last) + kernels.NO_ROWS * 2)

    def coarser(self) -> Level:
        h, w = self.size
        coarse = borrow_level(Level, 1, (h + 1) // 2, (w + 1) // 2, self.channels)
        in_bands(kernels.coarsen_mask, 1, self.active.shape[0] // 2, self.active, h, w, coarse.inv, coarse.east, coarse.south)
        coarse.find_runs(coarse.inv)
        return coarse

    def _smooth_pass(self, coarse_rhs, from_zero, rows) -> None:
        kernels.fine_smooth_and_restrict(*self.images, self.row_ptr, self.runs, coarse_rhs, rows)

    def _correct_pass(self, coarse_values, gain, rows) -> float:
        return kernels.fine_correct_and_smooth(*self.images, self.row_ptr, self.runs, coarse_values, gain, rows)


#: Coarsest grids with at most this many variables are solved with their operator's dense inverse (a few
#: milliseconds to make, and no scipy.sparse to import for it); bigger ones (the preview's) by sparse LU.
DENSE_VARIABLES = 400


class CoarsestSolver:
    """The exact solve on the coarsest level, made once per hierarchy."""

    def __init__(self, level: Level):
        self.active, diagonal, rows, cols, values = level.couplings()
        n = self.active.size
        if n <= DENSE_VARIABLES:
            matrix = np.zeros((n, n))
            matrix[np.arange(n), np.arange(n)] = diagonal
            matrix[rows, cols] = values  # every (row, column) pair occurs once
            self.solve = np.linalg.inv(matrix).__matmul__
        else:
            import scipy.sparse as sp
            import scipy.sparse.linalg as spla

            matrix = sp.csc_matrix((np.concatenate([diagonal, values]),
                                    (np.concatenate([np.arange(n), rows]), np.concatenate([np.arange(n), cols]))),
                                   shape=(n, n))
            self.solve = spla.splu(matrix).solve


def borrow_level(kind: type, depth: int, h: int, w: int, channels: int) -> Grid:
    """A level of ``kind`` for an h×w grid at ``depth``, the pool's if it fits (else a new one); the stencil and
    right-hand side are left for the kernels to write. A coarse level's values are zero."""
    level = SCRATCH.lend(depth)
    if not isinstance(level, kind) or not level.fits(h, w, channels):
        return kind(depth, h, w, channels)
    level.fit(h, w)
    if depth > 0:  # values are the only array read before they are written (and old ones could be NaN)
        level.values.fill(0)
    return level
