"""Random linear-quadratic problems shared by the gddpg.gps tests."""

from __future__ import annotations

import numpy as np

from gddpg.gps import LinearGaussianDynamics, LinearGaussianPolicy, QuadraticCost


def random_system(rng: np.random.Generator, dX: int = 4, dU: int = 2, radius: float = 1.1):
    """A random (A, B) with spectral radius ``radius`` (unstable but, generically, controllable)."""
    A = rng.standard_normal((dX, dX))
    A *= radius / np.max(np.abs(np.linalg.eigvals(A)))
    B = rng.standard_normal((dX, dU))
    return A, B


def random_pd(rng: np.random.Generator, n: int, lo: float = 0.5) -> np.ndarray:
    M = rng.standard_normal((n, n))
    return M @ M.T / n + lo * np.eye(n)


def lq_problem(rng: np.random.Generator, T: int = 20, dX: int = 4, dU: int = 2, noise: float = 0.01):
    A, B = random_system(rng, dX, dU, radius=0.95)
    c = 0.1 * rng.standard_normal(dX)
    dyn = LinearGaussianDynamics.time_invariant(
        A, B, T, c=c, cov=noise * np.eye(dX), x0_mean=rng.standard_normal(dX), x0_cov=0.1 * np.eye(dX)
    )
    cost = QuadraticCost.time_invariant(random_pd(rng, dX), random_pd(rng, dU, 0.2), T, Q_final=random_pd(rng, dX))
    return dyn, cost


def random_policy(rng: np.random.Generator, T: int, dX: int, dU: int, scale: float = 0.3) -> LinearGaussianPolicy:
    K = scale * rng.standard_normal((T, dU, dX))
    k = scale * rng.standard_normal((T, dU))
    cov = np.stack([random_pd(rng, dU, 0.3) * 0.5 for _ in range(T)])
    return LinearGaussianPolicy(K, k, cov)
