"""The direct membrane solver: SuperLU on the masked 5-point system, the reference the multigrid is checked against.

The discretisation is the one every solver of :mod:`mixmedia.engine.poisson` shares: the 5-point Laplacian on Ω whose
neighbours across the image border are left out, the boundary values read from Ω's outer ring.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

if TYPE_CHECKING:  # scipy.sparse is imported where it is used: start-up pays only for the solvers that run
    import scipy.sparse as sp

_CROSS = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], np.float32)


def boundary_sum(outside: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """For each pixel of Ω, the sum of ``outside`` over its 4-neighbours that are not in Ω."""
    mask8 = omega.view(np.uint8)
    ring = cv2.bitwise_and(outside, outside, mask=1 - mask8)
    total = cv2.filter2D(ring, -1, _CROSS, borderType=cv2.BORDER_CONSTANT)
    return cv2.bitwise_and(total, total, mask=mask8)


def laplacian_matrix(omega: np.ndarray) -> sp.csc_matrix:
    """The masked −Δ on the pixels of Ω in row-major order (degree counts in-image neighbours)."""
    import scipy.sparse as sp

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
    """The exact membrane by a sparse LU factorisation — the reference solver, far slower than the multigrid.

    ``outside`` may be H×W or H×W×C: the channels share one factorisation. COLAMD ordering: on
    clustering masks it factors much faster than minimum degree, for somewhat more fill
    (``bench/fuse.py`` times the solvers).
    """
    import scipy.sparse.linalg as spla

    d = np.zeros(outside.shape, np.float32)
    if omega.any():
        factor = spla.splu(laplacian_matrix(omega), permc_spec="COLAMD")
        d[omega] = factor.solve(boundary_sum(outside, omega)[omega].astype(np.float64))
    return d
