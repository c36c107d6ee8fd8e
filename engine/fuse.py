"""Stage 5, gradient-domain fusion (Pérez et al. 2003), one stage at a time.

Inside the mask Ω the result f has the gradients of ``src`` and meets ``base`` on Ω's boundary;
outside Ω it is ``base``. Written as the correction ``d = f − src``: Δd = 0 in Ω with
d = base − src on the pixels next to Ω, Neumann at the image border. A piece of Ω that touches
no outside pixel (Ω is the whole image, or a piece bounded only by the frame) has no boundary
value: its correction is the constant that keeps the mean of ``base`` there.
"""

from __future__ import annotations

import cv2
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import MixmediaError


def _check(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> None:
    if base.shape != src.shape or base.ndim != 3:
        raise MixmediaError(f"fuse: base {base.shape} and source {src.shape} must be the same H×W×C")
    if mask.shape != base.shape[:2] or mask.dtype != bool:
        raise MixmediaError(f"fuse: mask must be bool {base.shape[:2]}, got {mask.dtype} {mask.shape}")


def _free_pieces(mask: np.ndarray) -> np.ndarray:
    """The pixels of Ω's pieces (4-connected) that have no neighbour outside Ω."""
    count, pieces = cv2.connectedComponents(mask.astype(np.uint8), connectivity=4)
    outside = ~mask
    touching = np.zeros(mask.shape, bool)
    touching[1:] |= outside[:-1]
    touching[:-1] |= outside[1:]
    touching[:, 1:] |= outside[:, :-1]
    touching[:, :-1] |= outside[:, 1:]
    anchored = np.zeros(count, bool)
    anchored[np.unique(pieces[touching & mask])] = True
    anchored[0] = True
    return mask & ~anchored[pieces]


def fuse(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Fuse ``src`` into ``base`` over ``mask`` with an exact (direct sparse) Poisson solve.

    Parameters
    ----------
    base, src : float32 H×W×C
    mask : bool H×W, the region Ω that takes ``src``'s gradients

    Returns
    -------
    float32 H×W×C, equal to ``base`` outside ``mask``.
    """
    _check(base, src, mask)
    out = base.astype(np.float32, copy=True)
    free = _free_pieces(mask)
    if free.any():
        count, pieces = cv2.connectedComponents(free.astype(np.uint8), connectivity=4)
        for c in range(base.shape[2]):
            diff = (base[..., c] - src[..., c]).astype(np.float64)
            offsets = np.bincount(pieces.ravel(), diff.ravel(), count) / np.maximum(np.bincount(pieces.ravel(), None, count), 1)
            out[..., c][free] = (src[..., c] + offsets[pieces])[free]
    solve = mask & ~free
    if solve.any():
        out[solve] = src[solve] + _membrane(base - src, solve)
    return out


def _membrane(boundary: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Solve Δd = 0 on ``omega`` (every piece touches the outside) with d = ``boundary`` outside it.

    Returns d at the pixels of ``omega`` (row-major order), N×C float32.
    """
    h, w = omega.shape
    index = -np.ones((h, w), np.int64)
    ys, xs = np.nonzero(omega)
    n = ys.size
    index[ys, xs] = np.arange(n)
    degree = np.zeros(n)
    rhs = np.zeros((n, boundary.shape[2]))
    rows, cols = [], []
    for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        qy, qx = ys + dy, xs + dx
        inside = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
        degree += inside
        p, qy, qx = np.nonzero(inside)[0], qy[inside], qx[inside]
        q = index[qy, qx]
        linked = q >= 0
        rows.append(p[linked])
        cols.append(q[linked])
        rhs[p[~linked]] += boundary[qy[~linked], qx[~linked]]
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    laplacian = sp.csc_matrix(
        (np.concatenate([degree, -np.ones(rows.size)]), (np.concatenate([np.arange(n), rows]), np.concatenate([np.arange(n), cols]))),
        shape=(n, n),
    )
    factor = spla.splu(laplacian, permc_spec="MMD_AT_PLUS_A")
    return factor.solve(rhs).astype(np.float32)
