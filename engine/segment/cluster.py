"""Stage 2, clustering the detail map into n levels with a 1-D Gaussian mixture (Brooks, Sec. 3.1)."""

from __future__ import annotations

import numpy as np
from ..errors import MixmediaError
from .mixture import fit_mixture

#: Pixels the mixture is fitted on; the thresholds then assign every pixel exactly.
SAMPLE_SIZE = 10_000


def cluster(detail: np.ndarray, n: int = 3, *, mask: np.ndarray | None = None, seed: int = 0) -> np.ndarray:
    """Split ``detail`` into ``n`` levels, 0 = lowest detail.

    A Gaussian mixture (EM, maximum likelihood) is fitted to a random subsample of the detail values;
    in 1-D its posterior argmax is a set of thresholds on D, found exactly from the pairwise
    intersections of the weighted component densities, so every pixel is assigned with one
    ``searchsorted``. Components are numbered by their mean.

    Parameters
    ----------
    detail : float32 H×W detail map
    n : number of levels (≥ 1)
    mask : optional bool H×W; only these pixels are fitted and labelled (others get 0)
    seed : subsample and EM initialisation seed
    """
    if n < 1:
        raise MixmediaError(f"cluster: the number of levels must be at least 1, got {n}")
    values = detail[mask] if mask is not None else detail.ravel()
    labels = np.zeros(detail.shape, np.uint8)
    if n == 1 or values.size == 0:
        return labels
    rng = np.random.default_rng(seed)
    sample = values if values.size <= SAMPLE_SIZE else values[rng.integers(0, values.size, SAMPLE_SIZE)]
    distinct = np.unique(sample).size
    if distinct < n:
        what = "uniform detail (a constant image?)" if distinct == 1 else f"only {distinct} distinct detail values"
        raise MixmediaError(f"cluster: the image has {what}; it cannot be split into {n} detail levels")
    mixture = fit_mixture(sample.reshape(-1, 1), n, reg_covar=1e-9, seed=seed)
    means = mixture.means.ravel()
    variances = mixture.covariances.ravel()
    weights = mixture.weights
    breaks, owners = thresholds(means, variances, weights)
    rank = np.empty(n, np.uint8)
    rank[np.argsort(means)] = np.arange(n)
    assigned = rank[owners][np.searchsorted(breaks, values, side="right")]
    if mask is None:
        labels[:] = assigned.reshape(detail.shape)
    else:
        labels[mask] = assigned
    return labels


def _log_density(x: np.ndarray, mean: np.ndarray, var: np.ndarray, weight: np.ndarray) -> np.ndarray:
    return np.log(weight) - 0.5 * np.log(2 * np.pi * var) - 0.5 * (x - mean) ** 2 / var


def thresholds(means: np.ndarray, variances: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact argmax regions of a 1-D weighted Gaussian mixture.

    Returns ``breaks`` (sorted, k values) and ``owners`` (k + 1 component indices): component
    ``owners[i]`` wins on the interval between ``breaks[i-1]`` and ``breaks[i]``.
    """
    candidates = []
    n = means.size
    for i in range(n):
        for j in range(i + 1, n):
            # log w_i N_i(x) = log w_j N_j(x) is a quadratic a x² + b x + c = 0.
            a = 0.5 / variances[j] - 0.5 / variances[i]
            b = means[i] / variances[i] - means[j] / variances[j]
            c = (
                0.5 * means[j] ** 2 / variances[j] - 0.5 * means[i] ** 2 / variances[i]
                + np.log(weights[i] / weights[j]) - 0.5 * np.log(variances[i] / variances[j])
            )
            roots = np.roots([a, b, c]) if abs(a) > 1e-300 else np.array([-c / b] if b else [])
            candidates.extend(r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12)
    points = np.unique(np.array(candidates, dtype=np.float64))
    probes = np.concatenate([[points[0] - 1.0] if points.size else [0.0], (points[:-1] + points[1:]) / 2, [points[-1] + 1.0] if points.size else []])
    winners = np.argmax(_log_density(probes[:, None], means, variances, weights), axis=1)
    keep = np.flatnonzero(winners[1:] != winners[:-1])
    return points[keep], winners[np.concatenate([[0], keep + 1])]
