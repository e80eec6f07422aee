"""Gaussian building blocks: the Normal-inverse-Wishart MAP fit of a joint Gaussian and its conditioning.

Both the dynamics fit (paper Alg. 1 line 7, ``fit_dynamics``) and the policy
linearization (line 8, ``linearize_policy``) fit a joint Gaussian over
``[inputs, outputs]`` at each time step and condition the outputs on the
inputs (cbfinn/gps ``python/gps/algorithm/algorithm_utils.py``, ``gauss_fit_joint_prior``;
Levine and Abbeel, NIPS 2014, Sec. 3.1):

    Sigma = (N Sigma_emp + Phi + N m / (N + m) (mu - mu0)(mu - mu0)^T) / (N + n0)
    F = (Sigma_ii^-1 Sigma_io)^T,   f = mu_o - F mu_i,   cov = Sigma_oo - F Sigma_ii F^T
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def symmetrize(a: np.ndarray) -> np.ndarray:
    """0.5 (A + A^T) over the last two axes."""
    return 0.5 * (a + np.swapaxes(a, -1, -2))


@dataclass(frozen=True)
class NIWPrior:
    """A Normal-inverse-Wishart prior over a D-dimensional Gaussian.

    Attributes:
        mu0: (D,) prior mean.
        Phi: (D, D) prior scatter matrix (a covariance times the pseudo-count).
        m: pseudo-count of the mean (reference: 1 times the prior strength).
        n0: pseudo-count of the covariance (reference: (N_gmm - 2 - D) / N_gmm
            times the strength; kept >= 0 here so that N + n0 > 0).
    """

    mu0: np.ndarray
    Phi: np.ndarray
    m: float
    n0: float


def fit_joint_gaussian(points: np.ndarray, prior: NIWPrior | None = None) -> tuple[np.ndarray, np.ndarray]:
    """MAP mean and covariance of ``points`` (N, D) with equal weights 1/N.

    Without a prior this is the empirical (biased, 1/N) covariance. The mean
    returned is the empirical one, as in the reference (the prior enters the
    covariance only).
    """
    n = points.shape[0]
    mu = points.mean(axis=0)
    diff = points - mu
    emp = symmetrize(diff.T @ diff / n)
    if prior is None:
        return mu, emp
    d = mu - prior.mu0
    sigma = (n * emp + prior.Phi + (n * prior.m) / (n + prior.m) * np.outer(d, d)) / (n + prior.n0)
    return mu, symmetrize(sigma)


def condition(
    mu: np.ndarray, sigma: np.ndarray, n_in: int, regularization: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear-Gaussian conditional of the last D - n_in coordinates given the first n_in.

    Args:
        mu: (D,) joint mean.
        sigma: (D, D) joint covariance.
        n_in: number of input coordinates.
        regularization: added to the input block's diagonal (scalar or (n_in,)).

    Returns:
        (F, f, cov): out ~ N(F in + f, cov), F of shape (D - n_in, n_in).
    """
    s_ii = sigma[:n_in, :n_in] + np.diag(np.broadcast_to(regularization, (n_in,)))
    s_io = sigma[:n_in, n_in:]
    chol = np.linalg.cholesky(s_ii)
    F = np.linalg.solve(chol.T, np.linalg.solve(chol, s_io)).T
    f = mu[n_in:] - F @ mu[:n_in]
    cov = symmetrize(sigma[n_in:, n_in:] - F @ s_ii @ F.T)
    return F, f, cov
