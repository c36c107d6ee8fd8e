"""Gaussian mixtures with full covariances, fitted by maximum-likelihood EM in plain numpy.

The engine fits only small mixtures (a few components, 1-D detail values or 2-D face points, at most
10 000 of them), so this replaces scikit-learn's ``GaussianMixture``, whose import alone costs over a
second of start-up. The model and the procedure are the same: k-means++ seeding and Lloyd iterations
for the initial responsibilities, then EM until the mean log-likelihood gains less than ``tol``.
Einsum instead of matrix products keeps the tiny arrays off BLAS's thread pool, whose start-up costs
more than the arithmetic on a busy machine. Deterministic for a seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Added to every component's weight sum, as scikit-learn does, so an empty component stays finite.
_EPS = 10 * np.finfo(np.float64).eps


@dataclass(frozen=True)
class Mixture:
    """Weights (k), means (k×d) and covariances (k×d×d) of a fitted mixture."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray

    @property
    def n_components(self) -> int:
        return self.weights.size

    def weighted_log_densities(self, points: np.ndarray) -> np.ndarray:
        """log(w_k N(x | μ_k, Σ_k)) for every point (rows) and component (columns)."""
        return _weighted_log_densities(points, self.weights, self.means, _precision_cholesky(self.covariances))

    def score(self, points: np.ndarray) -> float:
        """Mean log-likelihood of ``points`` (m×d)."""
        return float(_logsumexp(self.weighted_log_densities(points)).mean())

    def predict(self, points: np.ndarray) -> np.ndarray:
        """Index of the component with the largest posterior for every point."""
        return np.argmax(self.weighted_log_densities(points), axis=1)


def fit_mixture(points: np.ndarray, n: int, *, reg_covar: float, seed: int = 0, tol: float = 1e-3,
                max_iter: int = 100) -> Mixture:
    """Maximum-likelihood mixture of ``n`` full-covariance Gaussians on ``points`` (m×d, m ≥ n).

    ``reg_covar`` is added to every covariance's diagonal (keeps them positive definite on few or
    repeated values). Stops when an EM step raises the mean log-likelihood by less than ``tol``,
    or after ``max_iter`` steps.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or len(points) < n or n < 1:
        raise ValueError(f"fit_mixture: need at least {n} points as an m×d array, got shape {points.shape}")
    labels = kmeans_labels(points, n, np.random.default_rng(seed))
    responsibilities = np.zeros((len(points), n))
    responsibilities[np.arange(len(points)), labels] = 1.0
    mixture = _maximise(points, responsibilities, reg_covar)
    previous = -np.inf
    for _ in range(max_iter):
        log_densities = mixture.weighted_log_densities(points)
        log_norm = _logsumexp(log_densities)
        current = float(log_norm.mean())
        mixture = _maximise(points, np.exp(log_densities - log_norm[:, None]), reg_covar)
        if abs(current - previous) < tol:
            break
        previous = current
    return mixture


def kmeans_labels(points: np.ndarray, n: int, rng: np.random.Generator, max_iter: int = 300) -> np.ndarray:
    """Cluster index of every point after greedy k-means++ seeding and Lloyd iterations."""
    centres = _kmeans_plus_plus(points, n, rng)
    labels = np.full(len(points), -1)
    for _ in range(max_iter):
        new_labels = np.argmin(_squared_distances(points, centres), axis=1)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
        for k in range(n):
            members = points[labels == k]
            if len(members):  # an empty cluster keeps its centre
                centres[k] = members.mean(axis=0)
    return labels


def _kmeans_plus_plus(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Centres drawn with probability ∝ squared distance to the nearest chosen one; of 2 + ⌊ln n⌋
    candidates per draw, the one that lowers the total squared distance most is kept."""
    trials = 2 + int(np.log(n))
    centres = [points[rng.integers(len(points))]]
    nearest = _squared_distances(points, centres[0][None])[:, 0]
    for _ in range(1, n):
        total = nearest.sum()
        if total > 0:
            picks = np.searchsorted(np.cumsum(nearest), rng.random(trials) * total, side="right")
            picks = np.minimum(picks, len(points) - 1)
        else:  # every point sits on a centre already
            picks = rng.integers(len(points), size=trials)
        candidates = np.minimum(nearest[:, None], _squared_distances(points, points[picks]))
        best = int(np.argmin(candidates.sum(axis=0)))
        centres.append(points[picks[best]])
        nearest = candidates[:, best]
    return np.array(centres)


def _squared_distances(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    return ((points[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)


def _maximise(points: np.ndarray, responsibilities: np.ndarray, reg_covar: float) -> Mixture:
    """The M-step: weights, means and regularised covariances from the responsibilities."""
    counts = responsibilities.sum(axis=0) + _EPS
    means = np.einsum("mk,md->kd", responsibilities, points) / counts[:, None]
    centred = points[None, :, :] - means[:, None, :]
    covariances = np.einsum("mk,kmd,kme->kde", responsibilities, centred, centred) / counts[:, None, None]
    covariances += reg_covar * np.eye(points.shape[1])
    return Mixture(counts / len(points), means, covariances)


def _precision_cholesky(covariances: np.ndarray) -> np.ndarray:
    """Upper-triangular P with P Pᵀ = Σ⁻¹, per component."""
    lower = np.linalg.cholesky(covariances)
    return np.transpose(np.linalg.inv(lower), (0, 2, 1))


def _weighted_log_densities(points, weights, means, precision_cholesky) -> np.ndarray:
    d = points.shape[1]
    whitened = np.einsum("md,kde->mke", points, precision_cholesky) - np.einsum("kd,kde->ke", means, precision_cholesky)
    log_det = np.log(np.diagonal(precision_cholesky, axis1=1, axis2=2)).sum(axis=1)
    return np.log(weights) - 0.5 * (d * np.log(2 * np.pi) + (whitened ** 2).sum(axis=2)) + log_det


def _logsumexp(values: np.ndarray) -> np.ndarray:
    top = values.max(axis=1)
    return top + np.log(np.exp(values - top[:, None]).sum(axis=1))
