"""Membrane solvers: Δd = 0 on a masked domain Ω with d given outside it, Neumann at the image border.

Every solver takes the boundary values ``outside`` (H×W float32; H×W×C for the direct one), of
which only the pixels of Ω's outer ring are read, and Ω (bool H×W, every 4-connected piece of
which touches a pixel outside Ω), and returns d on the full grid (zero outside Ω). They share one
discretisation, the 5-point Laplacian whose neighbours across the image border are left out:

* :func:`membrane_direct` — SuperLU on the masked system, the reference (seconds per megapixel);
* :func:`membrane_multigrid` — conjugate gradients preconditioned with a multigrid V-cycle
  (masked Jacobi at full resolution, Galerkin-aggregated 5-point stencils below), started from the
  pyramid guess; exact to a stated tolerance, or a fixed few iterations for a preview;
* :func:`membrane_pyramid` — a normalised convolution pyramid (after Farbman et al. 2011; Shepard
  weights, not their optimised kernels), a few passes over the image: only a first guess, several
  8-bit levels off in the middle of big pieces.

The full-resolution work is done with OpenCV primitives on the full grid: at 40 % coverage that
wastes some arithmetic but beats gathering the unknowns into a sparse vector by a wide margin.
"""

from __future__ import annotations

import cv2
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: The 5-point Laplacian; with BORDER_REFLECT the missing neighbour across the frame is the pixel
#: itself, which drops that term: exactly the Neumann condition of the discrete problem.
_LAPLACE = np.array([[0, 1, 0], [1, -4, 1], [0, 1, 0]], np.float32)
_CROSS = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], np.float32)
_REFLECT = cv2.BORDER_REFLECT

#: Damped Jacobi weight: 4/5 gives the best smoothing factor (0.6) for the 5-point Laplacian.
_OMEGA = 0.8
#: One Jacobi sweep as a single filter: e + ω/4·Δe.
_JACOBI = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], np.float32) * (_OMEGA / 4) + np.array(
    [[0, 0, 0], [0, 1 - _OMEGA, 0], [0, 0, 0]], np.float32
)
#: Grids smaller than this (in either side) are solved directly.
_COARSEST = 24


def _masked(image: np.ndarray, mask8: np.ndarray) -> np.ndarray:
    """``image`` where ``mask8`` is set, 0 elsewhere (a bitwise AND on the float bits: one fast pass)."""
    return cv2.bitwise_and(image, image, mask=mask8)


def boundary_sum(outside: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """For each pixel of Ω, the sum of ``outside`` over its 4-neighbours that are not in Ω."""
    mask8 = omega.view(np.uint8)
    ring = cv2.bitwise_and(outside, outside, mask=1 - mask8)
    return _masked(cv2.filter2D(ring, -1, _CROSS, borderType=_REFLECT), mask8)


def apply_laplacian(x: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """A·x for the masked operator A = −Δ on Ω (x is zero outside Ω; ``inside`` is Ω as float32 0/1)."""
    return cv2.multiply(cv2.filter2D(x, -1, -_LAPLACE, borderType=_REFLECT), inside)


# --------------------------------------------------------------------------------------- direct


def laplacian_matrix(omega: np.ndarray) -> sp.csc_matrix:
    """The masked −Δ on the pixels of Ω in row-major order (degree counts in-image neighbours)."""
    h, w = omega.shape
    index = -np.ones((h, w), np.int64)
    ys, xs = np.nonzero(omega)
    n = ys.size
    index[ys, xs] = np.arange(n)
    degree = np.zeros(n)
    rows, cols = [], []
    for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        qy, qx = ys + dy, xs + dx
        inside = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
        degree += inside
        q = np.full(n, -1)
        q[inside] = index[qy[inside], qx[inside]]
        rows.append(np.nonzero(q >= 0)[0])
        cols.append(q[q >= 0])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    diagonal = np.arange(n)
    values = np.concatenate([degree, -np.ones(rows.size)])
    return sp.csc_matrix((values, (np.concatenate([diagonal, rows]), np.concatenate([diagonal, cols]))), shape=(n, n))


def membrane_direct(outside: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """The exact membrane by a sparse LU factorisation — the reference solver (seconds per megapixel).

    ``outside`` may be H×W or H×W×C: the channels share one factorisation. COLAMD ordering
    factors 6× faster than minimum degree on clustering masks for 1.7× the fill.
    """
    d = np.zeros(outside.shape, np.float32)
    if omega.any():
        factor = spla.splu(laplacian_matrix(omega), permc_spec="COLAMD")
        d[omega] = factor.solve(boundary_sum(outside, omega)[omega].astype(np.float64))
    return d


# -------------------------------------------------------------------------------------- pyramid


def _down(image: np.ndarray) -> np.ndarray:
    return cv2.pyrDown(image)


def _up(image: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    return cv2.pyrUp(image, dstsize=(shape[1], shape[0]))


#: Power p of the summed pyramid kernel, which falls off as r^-p: Shepard interpolation of the ring
#: values with that power. Each coarser level is added with weight 2^(2−p) relative to the one
#: below it (a level's blob of mass 1 covers 4× the pixels of the one below).
_SHEPARD_POWER = 3.0


def membrane_pyramid(outside: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """An approximate membrane: the boundary values spread by a pyramid kernel, then normalised.

    The ring values and the ring indicator go down a Gaussian pyramid together and come back up,
    each level added with a weight; the ratio of the two is a smooth interpolant of the ring values
    (exact where Ω is a 1-px sliver). Cost: about six passes over the image.
    """
    mask8 = omega.view(np.uint8)
    ring = np.zeros(omega.shape, np.uint8)
    ring[cv2.dilate(mask8, _CROSS.astype(np.uint8)) > mask8] = 1
    stack = cv2.merge([cv2.bitwise_and(outside, outside, mask=ring), ring.astype(np.float32)])
    pyramid = [stack]
    while min(pyramid[-1].shape[:2]) > 2:
        pyramid.append(_down(pyramid[-1]))
    total = pyramid[-1]
    for level in reversed(pyramid[:-1]):
        total = level + np.float32(2.0 ** (2 - _SHEPARD_POWER)) * _up(total, level.shape[:2])
    value, weight = total[..., 0], total[..., 1]
    return _masked(value / np.maximum(weight, 1e-20), mask8)


# ------------------------------------------------------------------------------------ multigrid


class _Stencil:
    """A coarse level's operator: a 5-point stencil with per-cell coefficients.

    (A·x)_i = diagonal_i·x_i − east_i·x_(i+1 column) − west… − south_i·x_(i+1 row) − north…;
    ``east``/``south`` hold the couplings to the next column/row (0 on the last). A cell with
    diagonal 0 is not a variable. The coefficients come from the level below by Galerkin
    aggregation over 2×2 blocks (Pᵀ·A·P with P the piecewise-constant prolongation), which keeps
    the capacity of every hole and the connectivity of every sliver, unlike re-discretising a
    coarsened mask.
    """

    def __init__(self, diagonal: np.ndarray, east: np.ndarray, south: np.ndarray):
        self.diagonal, self.east, self.south = diagonal, east, south
        self.shape = diagonal.shape
        self.active = diagonal > 0
        self.inside = self.active.astype(np.float32)
        self.step = np.divide(np.float32(_OMEGA), diagonal, out=np.zeros_like(diagonal), where=self.active)

    @classmethod
    def finest(cls, omega: np.ndarray) -> "_Stencil":
        """The masked −Δ of the full-resolution problem (Dirichlet neighbours count in the diagonal)."""
        inside = omega.astype(np.float32)
        degree = cv2.filter2D(np.ones_like(inside), -1, _CROSS, borderType=cv2.BORDER_CONSTANT)
        east = np.zeros_like(inside)
        east[:, :-1] = inside[:, :-1] * inside[:, 1:]
        south = np.zeros_like(inside)
        south[:-1] = inside[:-1] * inside[1:]
        return cls(degree * inside, east, south)

    def apply(self, x: np.ndarray) -> np.ndarray:
        y = self.diagonal * x
        coupled = self.east[:, :-1] * x[:, 1:]
        y[:, :-1] -= coupled
        y[:, 1:] -= self.east[:, :-1] * x[:, :-1]
        y[:-1] -= self.south[:-1] * x[1:]
        y[1:] -= self.south[:-1] * x[:-1]
        return y

    def coarser(self) -> "_Stencil":
        h, w = self.shape
        pad = lambda a: np.pad(a, ((0, h % 2), (0, w % 2)))  # noqa: E731 — padded cells are not variables
        d, e, s = pad(self.diagonal), pad(self.east), pad(self.south)
        blocks = lambda a: (a[0::2, 0::2], a[0::2, 1::2], a[1::2, 0::2], a[1::2, 1::2])  # noqa: E731
        d00, d01, d10, d11 = blocks(d)
        e00, e01, e10, e11 = blocks(e)
        s00, s01, s10, s11 = blocks(s)
        diagonal = d00 + d01 + d10 + d11 - 2 * (e00 + e10 + s00 + s01)
        return _Stencil(diagonal, e01 + e11, s10 + s11)

    def matrix(self) -> sp.csc_matrix:
        index = -np.ones(self.shape, np.int64)
        index[self.active] = np.arange(int(self.active.sum()))
        rows, cols, values = [index[self.active]], [index[self.active]], [self.diagonal[self.active]]
        for coupling, a, b in ((self.east[:, :-1], index[:, :-1], index[:, 1:]), (self.south[:-1], index[:-1], index[1:])):
            linked = coupling > 0
            for p, q in ((a, b), (b, a)):
                rows.append(p[linked])
                cols.append(q[linked])
                values.append(-coupling[linked])
        n = int(self.active.sum())
        values = np.concatenate(values).astype(np.float64)
        return sp.csc_matrix((values, (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


class _Hierarchy:
    """The levels of the multigrid: the full-resolution Ω, then Galerkin stencils down to a direct solve."""

    def __init__(self, omega: np.ndarray):
        self.omega = omega
        self.inside = omega.astype(np.float32)
        self.levels = [_Stencil.finest(omega).coarser()]
        while min(self.levels[-1].shape) > _COARSEST:
            self.levels.append(self.levels[-1].coarser())
        coarsest = self.levels[-1]
        self.factor = spla.splu(coarsest.matrix()) if coarsest.active.any() else None

    def solve_coarsest(self, rhs: np.ndarray) -> np.ndarray:
        e = np.zeros_like(rhs)
        if self.factor is not None:
            active = self.levels[-1].active
            e[active] = self.factor.solve(rhs[active].astype(np.float64))
        return e


def _sum_blocks(x: np.ndarray) -> np.ndarray:
    """The restriction Pᵀ: the sum over each 2×2 block (odd sizes padded with zeros)."""
    h, w = x.shape
    if h % 2 or w % 2:
        x = cv2.copyMakeBorder(x, 0, h % 2, 0, w % 2, cv2.BORDER_CONSTANT, value=0)
    return cv2.resize(x, (x.shape[1] // 2, x.shape[0] // 2), interpolation=cv2.INTER_AREA) * np.float32(4)


def _spread_blocks(x: np.ndarray, shape: tuple[int, int], inside: np.ndarray) -> np.ndarray:
    """The prolongation P: each coarse value copied to its 2×2 block, kept only on the variables."""
    up = cv2.resize(x, (x.shape[1] * 2, x.shape[0] * 2), interpolation=cv2.INTER_NEAREST)
    return cv2.multiply(np.ascontiguousarray(up[: shape[0], : shape[1]]), inside)


#: Piecewise-constant prolongation undershoots smooth errors; over-correcting by this factor is
#: the classic remedy for aggregation multigrid (it keeps the V-cycle symmetric and positive).
_COARSE_GAIN = np.float32(1.6)


def _vcycle_coarse(hierarchy: _Hierarchy, level: int, rhs: np.ndarray, sweeps: int) -> np.ndarray:
    if level == len(hierarchy.levels) - 1:
        return hierarchy.solve_coarsest(rhs)
    grid = hierarchy.levels[level]
    e = _smooth_stencil(grid, grid.step * rhs, rhs, sweeps - 1)
    coarse = _vcycle_coarse(hierarchy, level + 1, _sum_blocks(rhs - grid.apply(e)), sweeps)
    e += _COARSE_GAIN * _spread_blocks(coarse, grid.shape, grid.inside)
    return _smooth_stencil(grid, e, rhs, sweeps)


def _smooth_stencil(grid: _Stencil, e: np.ndarray, rhs: np.ndarray, sweeps: int) -> np.ndarray:
    for _ in range(sweeps):
        e = e + grid.step * (rhs - grid.apply(e))
    return e


def _smooth(e: np.ndarray, rhs_step: np.ndarray, inside: np.ndarray, sweeps: int) -> np.ndarray:
    for _ in range(sweeps):
        e = cv2.multiply(cv2.add(cv2.filter2D(e, -1, _JACOBI, borderType=_REFLECT), rhs_step), inside)
    return e


def _vcycle(hierarchy: _Hierarchy, rhs: np.ndarray, sweeps: int) -> np.ndarray:
    """An approximate solution of A·e = rhs at full resolution: a symmetric V(sweeps, sweeps) cycle from e = 0."""
    rhs_step = rhs * np.float32(_OMEGA / 4)
    e = _smooth(rhs_step, rhs_step, hierarchy.inside, sweeps - 1)
    residual = rhs - apply_laplacian(e, hierarchy.inside)
    coarse = _vcycle_coarse(hierarchy, 0, _sum_blocks(residual), sweeps)
    e += _COARSE_GAIN * _spread_blocks(coarse, rhs.shape, hierarchy.inside)
    return _smooth(e, rhs_step, hierarchy.inside, sweeps)


def membrane_multigrid(
    outside: np.ndarray,
    omega: np.ndarray,
    tolerance: float = 5e-4,
    sweeps: int = 2,
    max_iterations: int = 60,
) -> np.ndarray:
    """The membrane by multigrid-preconditioned conjugate gradients, from the pyramid's guess.

    Stops when the preconditioned residual — one V-cycle's estimate of the remaining error — is
    below ``tolerance`` everywhere (values on the 0..1 scale), or after ``max_iterations``
    (``tolerance=0`` runs exactly that many: the fast preview). ``outside`` may be H×W×C: the
    channels share the multigrid hierarchy and are solved one after the other.
    """
    hierarchy = _Hierarchy(omega)
    if outside.ndim == 3:
        planes = [np.ascontiguousarray(outside[..., c]) for c in range(outside.shape[2])]
        return cv2.merge([_pcg(hierarchy, plane, tolerance, sweeps, max_iterations) for plane in planes])
    return _pcg(hierarchy, outside, tolerance, sweeps, max_iterations)


def _pcg(hierarchy: _Hierarchy, outside: np.ndarray, tolerance: float, sweeps: int, max_iterations: int) -> np.ndarray:
    """Conjugate gradients in the flexible (Polak–Ribière) form, robust to round-off in the preconditioner."""
    inside = hierarchy.inside
    d = membrane_pyramid(outside, hierarchy.omega)
    r = boundary_sum(outside, hierarchy.omega) - apply_laplacian(d, inside)
    z = _vcycle(hierarchy, r, sweeps)
    p = z
    rz = float(np.dot(r.ravel(), z.ravel()))
    for _ in range(max_iterations):
        if not cv2.norm(z, cv2.NORM_INF) > tolerance:
            break
        q = apply_laplacian(p, inside)
        alpha = np.float32(rz / float(np.dot(p.ravel(), q.ravel())))
        d += alpha * p
        r -= alpha * q
        z = _vcycle(hierarchy, r, sweeps)
        rz_old, rz = rz, float(np.dot(r.ravel(), z.ravel()))
        # β = z_new·(r_new − r_old) / (z_old·r_old), and r_new − r_old = −α·q.
        beta = -float(alpha) * float(np.dot(z.ravel(), q.ravel())) / rz_old
        p = z + np.float32(beta) * p
    return d
