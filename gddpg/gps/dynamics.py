"""Time-varying linear-Gaussian dynamics fitted to sample trajectories (paper Alg. 1 line 7, ``fit_dynamics``).

x_{t+1} ~ N(F_t [x_t; u_t] + f_t, cov_t), t = 0 .. T-1, fitted per time step
as the conditional of a joint Gaussian over [x_t, u_t, x_{t+1}] (MAP under a
Normal-inverse-Wishart prior), the prior coming from a Gaussian mixture over
the pooled points of the last few iterations (:class:`DynamicsPrior`): Levine and
Abbeel, "Learning Neural Network Policies with Guided Policy Search under Unknown
Dynamics", NIPS 2014, Sec. 3.1; cbfinn/gps ``python/gps/algorithm/dynamics/dynamics_lr_prior.py``
and ``dynamics_prior_gmm.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gddpg.gps.gaussian import NIWPrior, condition, fit_joint_gaussian
from gddpg.gps.gmm import GaussianMixture, cluster_count
from gddpg.validation import check_array, check_int, check_positive


@dataclass
class LinearGaussianDynamics:
    """x_{t+1} ~ N(F_t [x_t; u_t] + f_t, cov_t), with x_0 ~ N(x0_mean, x0_cov).

    Attributes:
        F: (T, dX, dX + dU) linear maps.
        f: (T, dX) offsets.
        cov: (T, dX, dX) process-noise covariances.
        x0_mean: (dX,) initial-state mean.
        x0_cov: (dX, dX) initial-state covariance.
    """

    F: np.ndarray
    f: np.ndarray
    cov: np.ndarray
    x0_mean: np.ndarray
    x0_cov: np.ndarray

    def __post_init__(self) -> None:
        self.F = check_array("F", self.F, 3)
        T, dX, dZ = self.F.shape
        if dZ <= dX:
            raise ValueError(f"F must have shape (T, dX, dX + dU) with dU >= 1; got {self.F.shape}")
        self.f = check_array("f", self.f, 2, (T, dX))
        self.cov = check_array("cov", self.cov, 3, (T, dX, dX))
        self.x0_mean = check_array("x0_mean", self.x0_mean, 1, (dX,))
        self.x0_cov = check_array("x0_cov", self.x0_cov, 2, (dX, dX))

    @property
    def T(self) -> int:
        return self.F.shape[0]

    @property
    def dX(self) -> int:
        return self.F.shape[1]

    @property
    def dU(self) -> int:
        return self.F.shape[2] - self.F.shape[1]

    @classmethod
    def time_invariant(
        cls,
        A: np.ndarray,
        B: np.ndarray,
        T: int,
        c: np.ndarray | None = None,
        cov: np.ndarray | None = None,
        x0_mean: np.ndarray | None = None,
        x0_cov: np.ndarray | None = None,
    ) -> LinearGaussianDynamics:
        """x_{t+1} = A x_t + B u_t + c + noise(cov) repeated over T steps (zeros where omitted)."""
        A, B = np.asarray(A, float), np.asarray(B, float)
        dX = A.shape[0]
        F = np.repeat(np.hstack([A, B])[None], T, axis=0)
        f = np.repeat((np.zeros(dX) if c is None else np.asarray(c, float))[None], T, axis=0)
        S = np.repeat((np.zeros((dX, dX)) if cov is None else np.asarray(cov, float))[None], T, axis=0)
        return cls(
            F, f, S, np.zeros(dX) if x0_mean is None else x0_mean, np.zeros((dX, dX)) if x0_cov is None else x0_cov
        )

    def sample(self, policy, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Roll ``policy`` (a :class:`~gddpg.gps.policy.LinearGaussianPolicy`) through these dynamics.

        Returns:
            (X, U) of shapes (n, T+1, dX) and (n, T, dU).
        """
        T, dX, dU = self.T, self.dX, self.dU
        X, U = np.empty((n, T + 1, dX)), np.empty((n, T, dU))
        X[:, 0] = rng.multivariate_normal(
            self.x0_mean,
            self.x0_cov,
            size=n,
            method="cholesky" if np.all(np.linalg.eigvalsh(self.x0_cov) > 0) else "eigh",
        )
        for t in range(T):
            U[:, t] = policy.act_batch(t, X[:, t], rng)
            mean = np.concatenate([X[:, t], U[:, t]], axis=1) @ self.F[t].T + self.f[t]
            X[:, t + 1] = mean + rng.multivariate_normal(np.zeros(dX), self.cov[t], size=n, method="eigh")
        return X, U


class DynamicsPrior:
    """GMM prior over pooled (x_t, u_t, x_{t+1}) points that persists across iterations.

    Call :meth:`update` with each iteration's samples (it keeps the last
    ``max_trajectories`` of them and refits the mixture, warm started), then
    pass the prior to :func:`fit_dynamics`.

    Args:
        max_trajectories: trajectories kept in the buffer (reference: 20).
        max_clusters: cluster count cap (reference: 50).
        min_samples_per_cluster: points per cluster (reference: 20);
            K = max(2, min(max_clusters, floor(N T / min_samples_per_cluster))).
        strength: multiplies the pseudo-counts m and n0 (reference: 1).
        max_iterations: EM iterations (reference: 100).
        regularization: added to cluster covariances (reference: 1e-6).
    """

    def __init__(
        self,
        max_trajectories: int = 20,
        max_clusters: int = 50,
        min_samples_per_cluster: int = 20,
        strength: float = 1.0,
        max_iterations: int = 100,
        regularization: float = 1e-6,
    ):
        self.max_trajectories = check_int("max_trajectories", max_trajectories, 1)
        self.max_clusters = check_int("max_clusters", max_clusters, 1)
        self.min_samples_per_cluster = check_int("min_samples_per_cluster", min_samples_per_cluster, 1)
        self.strength = check_positive("strength", strength, 0.0)
        self.gmm = GaussianMixture(max_iterations=max_iterations, regularization=regularization)
        self.X: np.ndarray | None = None
        self.U: np.ndarray | None = None

    @staticmethod
    def points(X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """[x_t, u_t, x_{t+1}] for every sample and step, shape (N, T, 2 dX + dU)."""
        return np.concatenate([X[:, :-1], U, X[:, 1:]], axis=2)

    def update(self, X: np.ndarray, U: np.ndarray) -> None:
        """Add trajectories X (N, T+1, dX), U (N, T, dU) and refit the mixture."""
        X = check_array("X", X, 3)
        U = check_array("U", U, 3, (X.shape[0], X.shape[1] - 1, None))
        if self.X is not None and (self.X.shape[1:] != X.shape[1:] or self.U.shape[2] != U.shape[2]):
            raise ValueError(
                f"X, U must match the prior's earlier samples: (*, {self.X.shape[1]}, {self.X.shape[2]}) and "
                f"(*, {self.U.shape[1]}, {self.U.shape[2]}); got {X.shape}, {U.shape}"
            )
        self.X = X if self.X is None else np.concatenate([self.X, X])[-self.max_trajectories :]
        self.U = U if self.U is None else np.concatenate([self.U, U])[-self.max_trajectories :]
        pts = self.points(self.X, self.U).reshape(-1, 2 * X.shape[2] + U.shape[2])
        self.gmm.fit(pts, cluster_count(pts.shape[0], self.max_clusters, self.min_samples_per_cluster))

    @property
    def dim(self) -> int | None:
        """2 dX + dU of the points, None before the first update."""
        return None if self.X is None else 2 * self.X.shape[2] + self.U.shape[2]

    def prior(self, points: np.ndarray) -> NIWPrior:
        """NIW prior for the fit of ``points`` (N, 2 dX + dU) of one time step."""
        if self.X is None:
            raise ValueError("the dynamics prior has no data: call update(X, U) first")
        return self.gmm.moments(points, self.strength)


def fit_dynamics(
    X: np.ndarray,
    U: np.ndarray,
    prior: DynamicsPrior | None = None,
    regularization: float = 1e-6,
    x0_var_floor: float = 1e-6,
) -> LinearGaussianDynamics:
    """Fit linear-Gaussian dynamics to sample trajectories (paper Alg. 1 line 7).

    Per time step t, the joint Gaussian of y = [x_t, u_t, x_{t+1}] over the N
    samples (weights 1/N) is the MAP estimate under the prior's NIW
    (reference: Sigma = (N Sigma_emp + Phi + N m/(N+m) (mu-mu0)(mu-mu0)^T) / (N+n0)),
    and the dynamics is its conditional: F = (S_zz^-1 S_zx')^T, f = mu_x' - F mu_z,
    cov = S_x'x' - F S_zz F^T. The regularizer on the [x, u] block keeps a
    zero-variance state coordinate (the reference produced NaNs there)
    harmless: its column of F shrinks to zero instead of blowing up.

    Units matter: the regularizer is absolute (as in the reference), so it acts
    as a ridge penalty that ignores coordinates whose spread is far below
    sqrt(regularization) (e.g. a force reading that varies by 1e-8 N). Why not
    a scale-free fit (every coordinate divided by its spread first): on the
    assembly env that lets the fit chase numerical noise in such coordinates
    (gains of 1e5), and the LQG then loses positive definiteness.

    Args:
        X: (N, T+1, dX) states, N >= 1.
        U: (N, T, dU) actions actually applied.
        prior: a :class:`DynamicsPrior` already updated with samples (usually
            including these); ``None`` for the plain maximum-likelihood fit.
        regularization: added to the [x, u] block's diagonal (reference: 1e-6).
        x0_var_floor: the initial-state covariance is diag(max(var(x0), floor)) (reference: 1e-6).

    Returns:
        The fitted :class:`LinearGaussianDynamics`.
    """
    X = check_array("X", X, 3)
    N, T1, dX = X.shape
    if T1 < 2:
        raise ValueError(f"X must have at least 2 time steps (T+1 >= 2); got shape {X.shape}")
    U = check_array("U", U, 3, (N, T1 - 1, None))
    regularization = check_positive("regularization", regularization, 0.0, inclusive_lo=True)
    x0_var_floor = check_positive("x0_var_floor", x0_var_floor, 0.0, inclusive_lo=True)
    T, dU = T1 - 1, U.shape[2]
    pts = DynamicsPrior.points(X, U)  # (N, T, D)
    if prior is not None:
        if prior.dim is None:
            raise ValueError("prior has no data: call prior.update(X, U) before fit_dynamics")
        if prior.dim != pts.shape[2]:
            raise ValueError(
                f"prior was fitted on points of dimension {prior.dim}; these have {pts.shape[2]} (2 dX + dU)"
            )
    n_in = dX + dU
    F, f, cov = np.empty((T, dX, n_in)), np.empty((T, dX)), np.empty((T, dX, dX))
    for t in range(T):
        niw = prior.prior(pts[:, t]) if prior is not None else None
        mu, sigma = fit_joint_gaussian(pts[:, t], niw)
        F[t], f[t], cov[t] = condition(mu, sigma, n_in, regularization)
    x0 = X[:, 0]
    return LinearGaussianDynamics(
        F=F, f=f, cov=cov, x0_mean=x0.mean(axis=0), x0_cov=np.diag(np.maximum(x0.var(axis=0), x0_var_floor))
    )
