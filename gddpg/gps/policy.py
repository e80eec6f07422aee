"""Time-varying linear-Gaussian controllers and the linearization of a deterministic actor (paper Alg. 1 line 8).

u_t ~ N(K_t x_t + k_t, cov_t) is the trajectory distribution p of eqs. (13)-(14)
(together with the dynamics); :func:`linearize_policy` gives p_hat_theta, the
actor's behaviour as such a controller, which the first sub-iteration's KL
constraint is measured against.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gddpg.gps.gaussian import NIWPrior, condition, fit_joint_gaussian, symmetrize
from gddpg.gps.gmm import GaussianMixture, cluster_count
from gddpg.validation import check_array, check_positive


@dataclass
class LinearGaussianPolicy:
    """u_t ~ N(K_t x_t + k_t, cov_t), t = 0 .. T-1.

    Attributes:
        K: (T, dU, dX) feedback gains.
        k: (T, dU) feedforward terms.
        cov: (T, dU, dU) action covariances (positive definite).
    """

    K: np.ndarray
    k: np.ndarray
    cov: np.ndarray
    chol: np.ndarray = field(init=False, repr=False)  # (T, dU, dU) lower Cholesky factors of cov
    precision: np.ndarray = field(init=False, repr=False)  # (T, dU, dU) cov^-1

    def __post_init__(self) -> None:
        self.K = check_array("K", self.K, 3)
        T, dU, _ = self.K.shape
        self.k = check_array("k", self.k, 2, (T, dU))
        self.cov = symmetrize(check_array("cov", self.cov, 3, (T, dU, dU)))
        try:
            self.chol = np.linalg.cholesky(self.cov)
        except np.linalg.LinAlgError as e:
            raise ValueError("cov must be positive definite at every time step") from e
        eye = np.eye(dU)
        inv_chol = np.linalg.solve(self.chol, np.broadcast_to(eye, self.cov.shape))
        self.precision = symmetrize(np.swapaxes(inv_chol, 1, 2) @ inv_chol)

    @property
    def T(self) -> int:
        return self.K.shape[0]

    @property
    def dU(self) -> int:
        return self.K.shape[1]

    @property
    def dX(self) -> int:
        return self.K.shape[2]

    @classmethod
    def constant(
        cls, T: int, dX: int, dU: int, variance: float | np.ndarray, mean: np.ndarray | None = None
    ) -> LinearGaussianPolicy:
        """Open-loop N(mean, variance I) (or N(mean, diag(variance))) at every step: the usual initial controller."""
        var = np.broadcast_to(np.asarray(variance, float), (dU,))
        if np.any(var <= 0):
            raise ValueError(f"variance must be > 0; got {variance!r}")
        k = np.zeros((T, dU)) if mean is None else np.broadcast_to(np.asarray(mean, float), (T, dU)).copy()
        return cls(np.zeros((T, dU, dX)), k, np.repeat(np.diag(var)[None], T, axis=0))

    def mean(self, t: int, x: np.ndarray) -> np.ndarray:
        """K_t x + k_t for one state (dX,) or a batch (n, dX)."""
        return x @ self.K[t].T + self.k[t]

    def act(self, t: int, x: np.ndarray, obs: np.ndarray | None, rng: np.random.Generator) -> np.ndarray:
        """Sample u_t for one state (the controller protocol of :func:`gddpg.gps.trajopt.sample_data`; ``obs`` is
        unused)."""
        return self.mean(t, x) + self.chol[t] @ rng.standard_normal(self.dU)

    def act_batch(self, t: int, X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Sample u_t for a batch of states (n, dX)."""
        return self.mean(t, X) + rng.standard_normal((X.shape[0], self.dU)) @ self.chol[t].T

    def log_prob(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """sum_t log N(u_t; K_t x_t + k_t, cov_t) for trajectories X (n, >=T, dX), U (n, T, dU); shape (n,)."""
        out = np.zeros(X.shape[0])
        for t in range(self.T):
            r = U[:, t] - self.mean(t, X[:, t])
            z = np.linalg.solve(self.chol[t], r.T)
            out += (
                -0.5 * np.sum(z * z, axis=0) - np.sum(np.log(np.diag(self.chol[t]))) - 0.5 * self.dU * np.log(2 * np.pi)
            )
        return out


class ActorController:
    """A deterministic actor plus Gaussian exploration noise, as a controller for :func:`gddpg.gps.trajopt.sample_data`.

    Args:
        actor: maps an observation (dO,) to an action (dU,) (the actor's mean u_theta(o)).
        noise_cov: (dU, dU) or (T, dU, dU) exploration covariance.
    """

    def __init__(self, actor: Callable[[np.ndarray], np.ndarray], noise_cov: np.ndarray):
        self.actor = actor
        cov = np.asarray(noise_cov, float)
        self.chol = np.linalg.cholesky(cov)

    def act(self, t: int, x: np.ndarray, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        chol = self.chol[t] if self.chol.ndim == 3 else self.chol
        mean = np.asarray(self.actor(obs), float)
        return mean + chol @ rng.standard_normal(mean.size)


class ResidualActorController:
    """The actor plus a trajectory update's change to the actor's linearization, as a controller for
    :func:`gddpg.gps.trajopt.sample_data`.

    u_t = u_theta(o_t) + (K_t - K_hat_t) x_t + (k_t - k_hat_t) + noise, where (K_hat, k_hat) is
    :func:`linearize_policy`'s p_hat of the actor (Alg. 1 line 8) and (K, k) the controller p that the
    KL-bounded update (line 9) made from it. With p = p_hat this is the actor itself; the update's
    change is applied where the linear fit of the actor holds (near its samples) and the actor's own
    feedback acts elsewhere. Executing p itself instead (Alg. 1 line 6 as printed) runs the linear fit
    of a bounded, nonlinear actor everywhere, including far from the five samples it was fitted to.

    Args:
        actor: maps an observation (dO,) to the actor's mean action (dU,).
        policy: p, the updated controller.
        reference: p_hat, the linearized actor p was updated from.
        noise_cov: (dU, dU) exploration covariance (the actor's, as :class:`ActorController`).
    """

    def __init__(
        self,
        actor: Callable[[np.ndarray], np.ndarray],
        policy: LinearGaussianPolicy,
        reference: LinearGaussianPolicy,
        noise_cov: np.ndarray,
    ):
        if (policy.T, policy.dU, policy.dX) != (reference.T, reference.dU, reference.dX):
            raise ValueError(
                f"policy and reference must have the same (T, dU, dX); got {(policy.T, policy.dU, policy.dX)} and "
                f"{(reference.T, reference.dU, reference.dX)}"
            )
        self.actor = actor
        self.dK, self.dk = policy.K - reference.K, policy.k - reference.k
        self.chol = np.linalg.cholesky(np.asarray(noise_cov, float))

    def act(self, t: int, x: np.ndarray, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        change = self.dK[t] @ x + self.dk[t]
        return np.asarray(self.actor(obs), float) + change + self.chol @ rng.standard_normal(change.size)


def linearize_policy(
    states: np.ndarray,
    actions: np.ndarray,
    noise_cov: np.ndarray,
    use_prior: bool = True,
    regularization: float = 1e-8,
    max_clusters: int = 50,
    min_samples_per_cluster: int = 20,
    strength: float = 1.0,
) -> LinearGaussianPolicy:
    """Fit a linear-Gaussian controller to a deterministic actor's behaviour (paper Alg. 1 line 8,
    ``linearize_policy``).

    At each t the joint Gaussian of [x_t, pi(o_t)] over the N samples (MAP
    under a GMM prior over the pooled [x, pi(o)] points of all steps) is
    conditioned on x_t: K_t = (S_xx^-1 S_xu)^T, k_t = mu_u - K_t mu_x. The
    controller's covariance is the conditional's (the linearization error)
    plus ``noise_cov``: a deterministic actor has no covariance of its own,
    so the exploration noise it is run with is supplied (as cbfinn/gps
    ``python/gps/algorithm/policy/policy_prior_gmm.py``, ``fit``, adds its policy's noise).

    Args:
        states: (N, T, dX) sample states x_t (the Markov state, not the actor's observation).
        actions: (N, T, dU) the actor's deterministic action u_theta(o_t) at the
            observation o_t that matches x_t (not the noisy executed action).
        noise_cov: (dU, dU) or (T, dU, dU) exploration covariance (positive definite).
        use_prior: pool all (x, pi) points into a GMM prior (reference behaviour).
        regularization: added to the state block's diagonal (reference: 1e-8).
        max_clusters, min_samples_per_cluster, strength: the GMM prior's settings
            (as :class:`gddpg.gps.dynamics.DynamicsPrior`).

    Returns:
        The :class:`LinearGaussianPolicy` p_hat_theta.
    """
    X = check_array("states", states, 3)
    N, T, dX = X.shape
    Pi = check_array("actions", actions, 3, (N, T, None))
    dU = Pi.shape[2]
    noise = check_array("noise_cov", noise_cov, np.ndim(noise_cov))
    if noise.shape not in ((dU, dU), (T, dU, dU)):
        raise ValueError(f"noise_cov must have shape ({dU}, {dU}) or ({T}, {dU}, {dU}); got {noise.shape}")
    noise = np.broadcast_to(noise, (T, dU, dU))
    if np.any(np.linalg.eigvalsh(symmetrize(noise)) <= 0):
        raise ValueError("noise_cov must be positive definite (a deterministic actor needs its exploration covariance)")
    regularization = check_positive("regularization", regularization, 0.0, inclusive_lo=True)
    pts = np.concatenate([X, Pi], axis=2)
    gmm = None
    if use_prior:
        gmm = GaussianMixture()
        flat = pts.reshape(-1, dX + dU)
        gmm.fit(flat, cluster_count(flat.shape[0], max_clusters, min_samples_per_cluster))
    K, k, cov = np.empty((T, dU, dX)), np.empty((T, dU)), np.empty((T, dU, dU))
    for t in range(T):
        niw: NIWPrior | None = gmm.moments(pts[:, t], strength) if gmm is not None else None
        mu, sigma = fit_joint_gaussian(pts[:, t], niw)
        K[t], k[t], Ss = condition(mu, sigma, dX, regularization)
        cov[t] = Ss + noise[t]
    return LinearGaussianPolicy(K, k, cov)
