"""The multigrid membrane solvers: aggregation multigrid (red–black Gauss–Seidel on Galerkin 2×2-aggregated 5-point
stencils, compiled loops in :mod:`.kernels`), by cycles to a tolerance or by one nested iteration (the preview).

The finest level keeps no image-size arrays but a mask (:class:`FineLevel`): the fused image is relaxed in place in
the output, which holds the base outside Ω, so a fusion's own memory is about 13 bytes a pixel (the mask, and the
coarser levels: a quarter of a Level's 36 bytes a cell, and so on down) beside the base, the source and the output.
The big levels run each pass in two row bands on two threads (bit-identical to one thread), and the work arrays
of a solve are kept for the next one of the same size (:mod:`.scratch`).
"""

from __future__ import annotations

import numpy as np

from . import kernels
from ..runtime.compiled import in_bands
from .grids import CoarsestSolver, FineLevel, Level, borrow_level
from .scratch import SCRATCH

#: Grids at most this big (on their longer side) are solved directly.
_COARSEST = 16


class Hierarchy:
    """Galerkin-aggregated levels from the full-resolution problem down to a direct solve.

    :meth:`bind` names the images a membrane problem is solved in (the output, holding its boundary values,
    and the guidance); each :meth:`cycle` then improves the fused image in the output.
    """

    def __init__(self, omega: np.ndarray, coarsest: int = _COARSEST, single_visits: int = 0):
        self.omega = np.ascontiguousarray(omega)
        finest = borrow_level(FineLevel, 0, *omega.shape, kernels.CHANNELS)
        finest.set_mask(self.omega)
        self.levels = [finest]
        while len(self.levels) == 1 or max(self.levels[-1].size) > coarsest:  # the finest level is never the coarsest
            self.levels.append(self.levels[-1].coarser())
        self.single_visits_from = len(self.levels) - 1 - single_visits
        self.coarsest = CoarsestSolver(self.levels[-1])

    def bind(self, out: np.ndarray, guidance: np.ndarray, corner: tuple[int, int] = (0, 0)) -> None:
        """Solve in ``out`` (an h×w×3 image holding the boundary values outside Ω, or a bigger one of which Ω is the
        crop at ``corner``) with the guidance ``guidance`` (the same size): see :class:`FineLevel`."""
        self.levels[0].bind(out, guidance, corner)

    def release(self) -> None:
        """Give the levels back to the pool (:mod:`.scratch`), the images they were bound to let go."""
        self.levels[0].bind(None, None, (0, 0))
        SCRATCH.give_back(self.levels)

    def cycle_until(self, tolerance: float, max_cycles: int, nested: bool = True) -> None:
        """Cycles until one's largest coarse correction is below ``tolerance``, or ``max_cycles``: from a nested
        iteration (:meth:`nested_iteration`: the error of about three cycles for the work of one and a half, so the
        cycle that meets the tolerance comes sooner), or from zero (not ``nested``)."""
        if nested and len(self.levels) > 1:
            self.nested_iteration()
        else:
            self.levels[0].start()
        for _ in range(max_cycles):
            if not self.cycle() > tolerance:
                break

    def cycle(self, k: int = 0) -> float:
        """One multigrid cycle on level k: levels[k].values improved towards A⁻¹·levels[k].rhs (from
        zero below the top). A Gauss–Seidel sweep either side of each coarse-grid correction; the
        coarse grid visited once from the finest level and twice from every other (a W-cycle below
        the top, which aggregation multigrid needs to converge independently of the number of
        levels). Returns the largest coarse correction, which bounds the error left (measured: the
        error after a cycle is a third to a half of it)."""
        level = self.levels[k]
        if k == len(self.levels) - 1:
            self._solve_coarsest(level)
            return 0.0
        coarse = self.levels[k + 1]
        level.smooth_and_restrict(coarse.rhs, k > 0)
        visits = 1 if k == 0 or k >= self.single_visits_from else 2
        for visit in range(visits):
            self.cycle(k + 1)
            largest = level.correct_and_smooth(coarse.values, _COARSE_GAIN)
            if visit < visits - 1:
                level.smooth_and_restrict(coarse.rhs, False)
        return float(largest)

    def preview(self) -> None:
        """The fast mode: one nested iteration, then cycles only while the last correction says
        the RMS error may still exceed :data:`_PREVIEW_RMS` (small problems with many small
        pieces, whose coarse levels are crude: about one in fifty such masks)."""
        correction = self.nested_iteration()
        ratio = _NESTED_ERROR_RATIO
        for _ in range(_PREVIEW_MAX_CYCLES):
            if correction * ratio <= _PREVIEW_RMS:
                return
            self.cycle()
            correction, ratio = self._correction_rms(), _CYCLE_ERROR_RATIO

    def _correction_rms(self) -> float:
        """The RMS of the last coarse correction of the finest level (0 with a single level)."""
        if len(self.levels) == 1:
            return 0.0
        coarse = self.levels[1]
        return float(_COARSE_GAIN) * float(np.sqrt(kernels.mean_square(coarse.values, coarse.row_ptr, coarse.runs)))

    def nested_iteration(self) -> float:
        """Full multigrid from the right-hand side: the problem restricted to every level (Pᵀ on
        the boundary sums — for a membrane, whose sources are all on the boundary, the aggregated
        problem is a coarse discretisation of the same membrane), solved on the coarsest, then on
        each finer level the coarser solution prolonged and improved by one cycle. On clustering
        masks it leaves the error of about three cycles from zero for the work of about one and a
        half (tests/test_fuse.py holds it to the preview's promise). Returns the RMS of the last correction."""
        finest = self.levels[0]
        finest.start()
        finest.restrict_residual(self.levels[1].rhs)
        for fine, coarse in zip(self.levels[1:], self.levels[2:]):
            in_bands(kernels.restrict_sum, 1, fine.inv.shape[0] // 2, fine.rhs, fine.row_ptr, fine.runs, coarse.rhs)
        self._solve_coarsest(self.levels[-1])
        for k in range(len(self.levels) - 2, -1, -1):
            level, coarse = self.levels[k], self.levels[k + 1]
            if k == 0:
                finest.add(coarse.values)
            else:
                in_bands(kernels.prolong, 1, level.last + 1, level.inv, level.values, coarse.values)
            level.smooth_and_restrict(coarse.rhs, False)
            self.cycle(k + 1)
            level.correct_and_smooth(coarse.values, _COARSE_GAIN)
        return self._correction_rms()

    def _solve_coarsest(self, level: Level) -> None:
        level.values[:] = 0
        active = self.coarsest.active
        if active.size:
            flat_rhs = level.rhs.reshape(-1, level.rhs.shape[2])
            level.values.reshape(flat_rhs.shape)[active] = self.coarsest.solve(flat_rhs[active].astype(np.float64))


#: The preview's hierarchy: a bigger coarsest grid, and V-cycles (one visit) on the two levels
#: above it: the small levels cost their calls more than their cells, and W there buys little
#: accuracy (well within the preview's aim) for noticeably more time.
_PREVIEW_COARSEST = 64
_PREVIEW_SINGLE_VISITS = 2
#: The preview's aim: RMS error at most this (0..1 scale; its promise is one level, 1/255).
_PREVIEW_RMS = 0.75 / 255
#: RMS error after a nested iteration / after a cycle, at most this times the RMS of its last
#: coarse correction (measured on 60 random blob masks: up to 0.22 and 0.39–0.51; median 0.17 and 0.31).
_NESTED_ERROR_RATIO = 0.25
_CYCLE_ERROR_RATIO = 0.5
_PREVIEW_MAX_CYCLES = 3


#: Piecewise-constant prolongation undershoots smooth errors (the Galerkin coarse operator is stiffer
#: than the rediscretised one); over-correcting by this factor is the classic remedy for aggregation
#: multigrid. On clustering masks 1.4 converges fastest (error about ×0.3 per cycle; 1.2 and 1.6
#: about ×0.5).
_COARSE_GAIN = np.float32(1.4)


def membrane_multigrid(outside: np.ndarray, omega: np.ndarray, tolerance: float = 2e-3, max_cycles: int = 40) -> np.ndarray:
    """The membrane by multigrid cycles from zero, until a cycle's largest coarse correction is
    below ``tolerance`` (on the 0..1 scale; the error left is below a half of it), or ``max_cycles``.

    ``outside`` may be H×W or H×W×C: the channels share the hierarchy and, three at a time, every pass.
    """
    return _solve_by_channel_groups(outside, omega, Hierarchy(omega), lambda hierarchy: hierarchy.cycle_until(tolerance, max_cycles))


def membrane_preview(outside: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """The fast preview (:meth:`Hierarchy.preview`): one nested iteration (full multigrid), RMS
    error a few tenths of a level, for about 1.5 cycles' work; more cycles where that may not do."""
    return _solve_by_channel_groups(outside, omega, _preview_hierarchy(omega), Hierarchy.preview)


def _preview_hierarchy(omega: np.ndarray) -> Hierarchy:
    return Hierarchy(omega, _PREVIEW_COARSEST, _PREVIEW_SINGLE_VISITS)


def _solve_by_channel_groups(outside: np.ndarray, omega: np.ndarray, hierarchy: Hierarchy, solve) -> np.ndarray:
    """Runs ``solve(hierarchy)`` (the hierarchy of Ω) for each group of three channels of
    ``outside`` (H×W or H×W×C), with no guidance (zero), and collects the solution on Ω (zero elsewhere)."""
    planes = outside if outside.ndim == 3 else outside[..., None]
    h, w, channels = planes.shape
    d = np.empty((h, w, channels), np.float32)
    group = kernels.CHANNELS
    for first in range(0, channels, group):
        count = min(group, channels - first)
        chunk = np.zeros((h, w, group), np.float32)
        chunk[..., :count] = planes[..., first : first + count]
        hierarchy.bind(chunk, np.zeros_like(chunk))
        solve(hierarchy)
        np.multiply(chunk[..., :count], hierarchy.omega[..., None], out=d[..., first : first + count])
    hierarchy.release()
    return d if outside.ndim == 3 else d[..., 0]


def fuse_in_place(out: np.ndarray, src: np.ndarray, omega: np.ndarray, corner: tuple[int, int], preview: bool) -> None:
    """out = src + d on Ω, d the membrane with boundary values base − src, where ``out`` holds the base on entry
    (it may be the base itself) and is left untouched outside Ω: Ω is the crop of the images (float32 H×W×3,
    C-contiguous, ``src`` not ``out``) whose top left corner is ``corner``. Nothing of image size is made: the
    fused image is relaxed where it ends (see :class:`FineLevel`).

    ``preview``: the fast preview (:meth:`Hierarchy.preview`) rather than cycles to the default tolerance.
    """
    hierarchy = _preview_hierarchy(omega) if preview else Hierarchy(omega)
    hierarchy.bind(out, src, corner)
    if preview:
        hierarchy.preview()
    else:
        hierarchy.cycle_until(*membrane_multigrid.__defaults__)
    hierarchy.release()
