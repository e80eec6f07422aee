"""A Gaussian mixture fitted by EM, used as the prior of the per-time-step fits.

GPS pools the points of many time steps and trajectories into a mixture
(cbfinn/gps ``python/gps/utility/gmm.py``; Levine and Abbeel, NIPS 2014, Sec. 3.1), so that a fit at one time step
from only N samples borrows strength from similar points elsewhere. :meth:`GaussianMixture.moments`
turns the mixture, weighted by the posterior of a set of query points, into
the Normal-inverse-Wishart prior of :func:`gddpg.gps.gaussian.fit_joint_gaussian`.
"""

from __future__ import annotations

import logging

import numpy as np

from gddpg.gps.gaussian import NIWPrior, symmetrize
from gddpg.validation import check_int, check_positive

log = logging.getLogger(__name__)


def _logsumexp(a: np.ndarray, axis: int) -> np.ndarray:
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    return np.squeeze(m, axis=axis) + np.log(np.sum(np.exp(a - m), axis=axis))


class GaussianMixture:
    """Full-covariance Gaussian mixture.

    Args:
        max_iterations: EM iterations at most (reference: 100).
        regularization: added to every cluster covariance's diagonal (reference: 1e-6).
        tolerance: stop when the mean log-likelihood improves by less than this.
        warm_start: start EM from the previous fit when the cluster count is unchanged.
    """

    def __init__(
        self, max_iterations: int = 100, regularization: float = 1e-6, tolerance: float = 1e-5, warm_start: bool = True
    ):
        self.max_iterations = check_int("max_iterations", max_iterations, 1)
        self.regularization = check_positive("regularization", regularization, 0.0, inclusive_lo=True)
        self.tolerance = check_positive("tolerance", tolerance, 0.0, inclusive_lo=True)
        self.warm_start = bool(warm_start)
        self.weights: np.ndarray | None = None  # (K,)
        self.means: np.ndarray | None = None  # (K, D)
        self.covs: np.ndarray | None = None  # (K, D, D)
        self.n_points = 0

    @property
    def n_clusters(self) -> int:
        return 0 if self.weights is None else self.weights.size

    def _factor(self) -> None:
        """Cache the clusters' inverse Cholesky factors and log-determinants (batched: two LAPACK calls for all K)."""
        chol = np.linalg.cholesky(self.covs)
        self._inv_chol = np.linalg.inv(chol)
        self._half_logdet = np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)

    def _log_joint(self, data: np.ndarray) -> np.ndarray:
        """log w_k + log N(x_n; mu_k, S_k), shape (N, K)."""
        dim = data.shape[1]
        K = self.n_clusters
        # L_k^-1 (x - mu_k) for all k in one matrix product: (K D, D) @ (D, N)
        z = (self._inv_chol.reshape(K * dim, dim) @ data.T).reshape(K, dim, -1) - (
            self._inv_chol @ self.means[:, :, None]
        )
        maha = np.sum(z * z, axis=1)  # (K, N)
        return (
            -0.5 * maha - self._half_logdet[:, None] - 0.5 * dim * np.log(2 * np.pi) + np.log(self.weights)[:, None]
        ).T

    def _m_step(self, data: np.ndarray, resp: np.ndarray) -> None:
        nk = resp.sum(axis=0) + 1e-12
        self.weights = nk / nk.sum()
        self.means = (resp.T @ data) / nk[:, None]
        dim = data.shape[1]
        # E[x x^T] per cluster minus the mean's outer product, batched over clusters
        K = nk.size
        # sum_n r_nk x_n x_n^T for all k in one matrix product: (K D, N) @ (N, D)
        second = ((resp[:, :, None] * data[:, None, :]).reshape(data.shape[0], K * dim).T @ data).reshape(
            K, dim, dim
        ) / nk[:, None, None]
        self.covs = symmetrize(second - self.means[:, :, None] * self.means[:, None, :]) + self.regularization * np.eye(
            dim
        )
        self._factor()

    def fit(self, data: np.ndarray, n_clusters: int) -> float:
        """EM on ``data`` (N, D); returns the final mean log-likelihood.

        Initialization (when not warm started): the points are sorted along
        their first principal direction and cut into ``n_clusters`` equal runs
        (deterministic, no random seed).
        """
        data = np.asarray(data, dtype=np.float64)
        n_clusters = check_int("n_clusters", n_clusters, 1, max(1, data.shape[0]))
        self.n_points = data.shape[0]
        if not (
            self.warm_start
            and self.n_clusters == n_clusters
            and self.means is not None
            and self.means.shape[1] == data.shape[1]
        ):
            centred = data - data.mean(axis=0)
            _, vecs = np.linalg.eigh(centred.T @ centred)
            order = np.argsort(centred @ vecs[:, -1])
            resp = np.zeros((data.shape[0], n_clusters))
            for k, idx in enumerate(np.array_split(order, n_clusters)):
                resp[idx, k] = 1.0
            self._m_step(data, resp)
        prev = -np.inf
        ll = -np.inf
        for it in range(self.max_iterations):
            logp = self._log_joint(data)
            norm = _logsumexp(logp, axis=1)
            ll = float(norm.mean())
            if it > 0 and abs(ll - prev) <= self.tolerance * max(1.0, abs(ll)):
                break
            prev = ll
            self._m_step(data, np.exp(logp - norm[:, None]))
        return ll

    def moments(self, points: np.ndarray, strength: float = 1.0) -> NIWPrior:
        """The NIW prior for a fit of ``points`` (N, D): the mixture's moments under the points' mean posterior weights.

        Reference: cluster weights are the posterior responsibilities averaged
        over the query points; mu0 and Phi are the mean and covariance of the
        mixture under those weights; m = strength, n0 = strength (N_gmm - 2 - D) / N_gmm
        (clipped at 0), and Phi is scaled by m.
        """
        if self.weights is None:
            raise ValueError("the mixture has not been fitted: call fit(data, n_clusters) first")
        logp = self._log_joint(np.asarray(points, dtype=np.float64))
        logw = _logsumexp(logp - _logsumexp(logp, axis=1)[:, None], axis=0) - np.log(points.shape[0])
        w = np.exp(logw - _logsumexp(logw, axis=0))
        mu0 = w @ self.means
        diff = self.means - mu0
        phi = np.einsum("k,kij->ij", w, self.covs) + (w[:, None] * diff).T @ diff
        dim = points.shape[1]
        m = float(strength)
        n0 = max(0.0, (self.n_points - 2.0 - dim) / self.n_points) * float(strength)
        return NIWPrior(mu0=mu0, Phi=symmetrize(phi) * m, m=m, n0=n0)


def cluster_count(n_points: int, max_clusters: int = 50, min_samples_per_cluster: int = 20) -> int:
    """Reference rule: K = max(2, min(max_clusters, floor(n_points / min_samples_per_cluster)))."""
    return max(2, min(max_clusters, n_points // min_samples_per_cluster))
