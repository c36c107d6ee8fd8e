"""Membrane solvers: Δd = 0 on a masked domain Ω with d given outside it, Neumann at the image border.

Every function here takes the boundary values ``outside`` (H×W float32, only the pixels of Ω's
outer ring are read) and Ω (bool H×W, every 4-connected piece of which touches a pixel outside
Ω), and returns d on the full grid (H×W float32, zero outside Ω). Three solvers share one
discretisation, the 5-point Laplacian whose neighbours across the image border are left out:

* :func:`membrane_direct` — SuperLU on the masked system, the reference (seconds per megapixel);
* :func:`membrane_multigrid` — conjugate gradients preconditioned with a masked geometric
  multigrid V-cycle, started from the pyramid guess; exact to a stated tolerance;
* :func:`membrane_pyramid` — a normalised convolution pyramid (after Farbman et al. 2011), a
  few passes over the image, approximate (an 8-bit level or two off in the middle of big pieces).

All of them work with OpenCV primitives on the full grid: at 40 % coverage that wastes some
arithmetic but beats gathering the unknowns into a sparse vector by a wide margin.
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


def apply_laplacian(x: np.ndarray, mask8: np.ndarray) -> np.ndarray:
    """A·x for the masked operator A = −Δ on Ω (x is zero outside Ω); the result is zero outside Ω."""
    return _masked(cv2.filter2D(x, -1, -_LAPLACE, borderType=_REFLECT), mask8)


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
    """The exact membrane by a sparse LU factorisation (the reference solver; O(n^1.5) time and memory)."""
    d = np.zeros(omega.shape, np.float32)
    if omega.any():
        factor = spla.splu(laplacian_matrix(omega), permc_spec="MMD_AT_PLUS_A")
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
_SHEPARD_POWER = 2.0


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


class _Grid:
    """One multigrid level: its Ω (uint8) and, on the coarsest, the LU factor of its system."""

    def __init__(self, omega: np.ndarray):
        self.omega = omega
        self.mask8 = omega.view(np.uint8)
        self.shape = omega.shape
        self.factor = None

    def coarser(self) -> "_Grid":
        """Ω on the grid of half the size: a coarse cell is in Ω when all four children are (Dirichlet wins)."""
        h, w = self.shape
        padded = cv2.copyMakeBorder(self.mask8 * np.uint8(4), 0, h % 2, 0, w % 2, cv2.BORDER_REPLICATE)
        quarter = cv2.resize(padded, ((w + 1) // 2, (h + 1) // 2), interpolation=cv2.INTER_AREA)
        return _Grid(quarter == 4)


def _hierarchy(omega: np.ndarray) -> list[_Grid]:
    grids = [_Grid(omega)]
    while min(grids[-1].shape) > _COARSEST and grids[-1].omega.any():
        grids.append(grids[-1].coarser())
    last = grids[-1]
    if last.omega.any():
        # A coarse piece can lose its last Dirichlet neighbour; a tiny shift keeps the system regular.
        matrix = laplacian_matrix(last.omega) + 1e-6 * sp.identity(int(last.omega.sum()), format="csc")
        last.factor = spla.splu(matrix.tocsc())
    return grids


def _restrict(residual: np.ndarray, coarse: _Grid) -> np.ndarray:
    """Sum over 2×2 children (the coarse operator is the plain 5-point one on spacing 2)."""
    h, w = residual.shape
    if h % 2 or w % 2:
        residual = cv2.copyMakeBorder(residual, 0, h % 2, 0, w % 2, cv2.BORDER_CONSTANT, value=0)
    summed = cv2.resize(residual, (coarse.shape[1], coarse.shape[0]), interpolation=cv2.INTER_AREA)
    return _masked(summed * 4, coarse.mask8)


def _prolong(coarse: np.ndarray, fine: _Grid) -> np.ndarray:
    h, w = fine.shape
    up = cv2.resize(coarse, (coarse.shape[1] * 2, coarse.shape[0] * 2), interpolation=cv2.INTER_LINEAR)
    return _masked(np.ascontiguousarray(up[:h, :w]), fine.mask8)


def _smooth(e: np.ndarray, rhs_step: np.ndarray, grid: _Grid, sweeps: int) -> np.ndarray:
    for _ in range(sweeps):
        e = _masked(cv2.add(cv2.filter2D(e, -1, _JACOBI, borderType=_REFLECT), rhs_step), grid.mask8)
    return e


def _vcycle(grids: list[_Grid], level: int, rhs: np.ndarray, sweeps: int) -> np.ndarray:
    """An approximate solution of A·e = rhs on ``grids[level]``: a V(sweeps, sweeps) cycle from e = 0."""
    grid = grids[level]
    if grid.factor is not None:
        e = np.zeros_like(rhs)
        e[grid.omega] = grid.factor.solve(rhs[grid.omega].astype(np.float64))
        return e
    if level == len(grids) - 1:
        return np.zeros_like(rhs)
    rhs_step = rhs * np.float32(_OMEGA / 4)
    e = _smooth(rhs_step, rhs_step, grid, sweeps - 1)
    residual = rhs - apply_laplacian(e, grid.mask8)
    e += _prolong(_vcycle(grids, level + 1, _restrict(residual, grids[level + 1]), sweeps), grid)
    return _smooth(e, rhs_step, grid, sweeps)


def membrane_multigrid(
    outside: np.ndarray,
    omega: np.ndarray,
    tolerance: float = 3e-4,
    sweeps: int = 2,
    max_iterations: int = 60,
) -> np.ndarray:
    """The membrane by multigrid-preconditioned conjugate gradients, from the pyramid's guess.

    Stops when the preconditioned residual — one V-cycle's estimate of the remaining error — is
    below ``tolerance`` everywhere (values on the 0..1 scale), or after ``max_iterations``
    (``tolerance=0`` runs exactly that many: the fast preview). The conjugate-gradient form is the
    flexible one (Polak–Ribière β), as the V-cycle's transfer operators are not exact transposes.
    """
    mask8 = omega.view(np.uint8)
    grids = _hierarchy(omega)
    d = membrane_pyramid(outside, omega)
    r = boundary_sum(outside, omega) - apply_laplacian(d, mask8)
    z = _vcycle(grids, 0, r, sweeps)
    p = z
    rz = float(np.dot(r.ravel(), z.ravel()))
    for _ in range(max_iterations):
        if not cv2.norm(z, cv2.NORM_INF) > tolerance:
            break
        q = apply_laplacian(p, mask8)
        alpha = np.float32(rz / float(np.dot(p.ravel(), q.ravel())))
        d += alpha * p
        r -= alpha * q
        z = _vcycle(grids, 0, r, sweeps)
        rz_old, rz = rz, float(np.dot(r.ravel(), z.ravel()))
        # Polak–Ribière: β = z_new·(r_new − r_old) / (z_old·r_old), and r_new − r_old = −α·q.
        beta = -float(alpha) * float(np.dot(z.ravel(), q.ravel())) / rz_old
        p = z + np.float32(beta) * p
    return d
