"""KL-constrained LQG: the trajectory update of the semi-supervisor (paper eqs. (13)-(14), Alg. 1 line 9).

* :func:`lqr` is the LQG backward pass. Without a previous controller it is
  plain (maximum-entropy) LQG; with one, it minimizes the Lagrangian of
  eq. (14) at a fixed multiplier eta, i.e. the augmented cost
  C~ = C / eta - log p_hat(u | x) (Levine and Abbeel, NIPS 2014, Sec. 3.2; cbfinn/gps
  ``python/gps/algorithm/traj_opt/traj_opt_lqr_python.py``).
* :func:`forward` propagates the state-action marginals of a controller
  through linear-Gaussian dynamics; :func:`kl_divergence` is the trajectory
  KL D_KL(p || p_hat) under the new controller's marginals.
* :func:`constrained_update` is the dual search on eta of eq. (14): decrease
  eta while the KL is below the trust region epsilon, increase it while above.
* :class:`TrustRegion` adapts epsilon from the predicted and actual cost
  improvement (Laplace estimates, :func:`expected_cost`), as the paper's
  Sec. III describes ("epsilon would be reduced once the actual improvement
  is far smaller than the expected one").
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from gddpg.gps.cost import QuadraticCost
from gddpg.gps.dynamics import LinearGaussianDynamics
from gddpg.gps.gaussian import symmetrize
from gddpg.gps.policy import LinearGaussianPolicy
from gddpg.validation import check_int, check_positive

log = logging.getLogger(__name__)

ETA_DELTA0 = 1e-4  # first increase of eta when Quu is not positive definite (reference: del0)
ETA_MAX = 1e16  # give up past this eta (reference)
ETA_MIN = 1e-8  # lower end of the dual bracket (reference)


class QuuNotPositiveDefinite(np.linalg.LinAlgError):
    """The backward pass found no positive-definite Q_uu (plain LQG, or eta past its bound)."""


@dataclass
class LQRInfo:
    """What the backward pass computed besides the controller.

    Attributes:
        Q: (T, dX+dU, dX+dU) Hessians of the (augmented, when ``prev_policy``
            was given: units of cost / eta plus KL terms) Q-function Q_t(z).
        q: (T, dX+dU) its linear terms (Q_t(z) = 1/2 z^T Q_t z + q_t^T z + const).
        V: (T+1, dX, dX) value Hessians, V_T the final cost.
        v: (T+1, dX) value linear terms.
        eta: the multiplier actually used (raised above the requested one when Q_uu was not PD).
    """

    Q: np.ndarray
    q: np.ndarray
    V: np.ndarray
    v: np.ndarray
    eta: float


@dataclass
class Marginals:
    """Gaussian marginals of z_t = [x_t; u_t] under a controller and dynamics.

    Attributes:
        mu: (T, dX+dU) means; sigma: (T, dX+dU, dX+dU) covariances.
        x_final_mean: (dX,) and x_final_cov: (dX, dX) of x_T.
    """

    mu: np.ndarray
    sigma: np.ndarray
    x_final_mean: np.ndarray
    x_final_cov: np.ndarray


@dataclass
class ActionLimits:
    """The box a controller's actions are clipped to when it runs, for a control-limited backward pass.

    Attributes:
        low, high: (dU,) the box (the env's action units).
        nominal: (T, dX) the states where the box is imposed on the mean action, the samples' mean states (the
            nominal trajectory of control-limited DDP).
    """

    low: np.ndarray
    high: np.ndarray
    nominal: np.ndarray

    def __post_init__(self) -> None:
        self.low, self.high = np.asarray(self.low, float), np.asarray(self.high, float)
        self.nominal = np.asarray(self.nominal, float)
        if self.low.shape != self.high.shape or self.low.ndim != 1 or np.any(self.low > self.high):
            raise ValueError(f"action limits need low <= high, both (dU,); got {self.low} and {self.high}")
        if self.nominal.ndim != 2:
            raise ValueError(f"nominal must be (T, dX); got shape {self.nominal.shape}")


def clip_policy(policy: LinearGaussianPolicy, limits: ActionLimits) -> LinearGaussianPolicy:
    """``policy`` as it runs in ``limits``' box, to first order at the nominal states: a mean action past a bound is
    held at it (k_t moved there) and its joint gets no feedback, as a clipped joint has none.

    The reference of a control-limited update (:func:`constrained_update`): the KL to a mean outside the box could
    not be closed by any controller inside it.
    """
    K, k = policy.K.copy(), policy.k.copy()
    mean = np.einsum("tux,tx->tu", K, limits.nominal) + k
    outside = (mean < limits.low) | (mean > limits.high)
    K[outside] = 0.0
    k = np.clip(mean, limits.low, limits.high) - np.einsum("tux,tx->tu", K, limits.nominal)
    return LinearGaussianPolicy(K, k, policy.cov.copy())


def _check_compatible(
    dynamics: LinearGaussianDynamics, cost: QuadraticCost | None = None, *policies: LinearGaussianPolicy | None
) -> None:
    T, dX, dU = dynamics.T, dynamics.dX, dynamics.dU
    if cost is not None and (cost.T, cost.dX, cost.dU) != (T, dX, dU):
        raise ValueError(f"cost has (T, dX, dU) = {(cost.T, cost.dX, cost.dU)}; the dynamics has {(T, dX, dU)}")
    for p in policies:
        if p is not None and (p.T, p.dX, p.dU) != (T, dX, dU):
            raise ValueError(f"policy has (T, dX, dU) = {(p.T, p.dX, p.dU)}; the dynamics has {(T, dX, dU)}")


def _augmented_step(
    C: np.ndarray, c: np.ndarray, prev: LinearGaussianPolicy | None, t: int, eta: float, dX: int
) -> tuple[np.ndarray, np.ndarray]:
    """C~_t = C_t / eta + [[K^T P K, -K^T P], [-P K, P]], c~_t = c_t / eta + [K^T P k; -P k] (P = prev cov^-1)."""
    Ct, ct = C / eta, c / eta
    if prev is None:
        return Ct, ct
    K, k, P = prev.K[t], prev.k[t], prev.precision[t]
    PK = P @ K
    Ct = Ct.copy()
    ct = ct.copy()
    Ct[:dX, :dX] += K.T @ PK
    Ct[:dX, dX:] -= PK.T
    Ct[dX:, :dX] -= PK
    Ct[dX:, dX:] += P
    ct[:dX] += K.T @ (P @ k)
    ct[dX:] -= P @ k
    return Ct, ct


def box_qp(
    H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iterations: int = 100, tolerance: float = 1e-10
) -> tuple[np.ndarray, np.ndarray]:
    """min_u 0.5 u^T H u + g^T u subject to lo <= u <= hi, for a positive-definite H: projected Newton
    (Bertsekas 1982; the box QP of control-limited DDP, Tassa, Mansard and Todorov, ICRA 2014).

    Each iteration clamps the dimensions that sit on a bound with the gradient pushing out, takes the Newton step
    on the free ones and projects it back into the box, halving it until the objective decreases.

    Args:
        H: (n, n) positive-definite Hessian.
        g: (n,) gradient at u = 0.
        lo, hi: (n,) the box, lo <= hi.
        max_iterations: Newton iterations at most.
        tolerance: stop when a step moves u by less than this (infinity norm).

    Returns:
        (u, free): the minimizer and the mask of the dimensions not on a bound.
    """

    def objective(u: np.ndarray) -> float:
        return float(0.5 * u @ H @ u + g @ u)

    def free_at(u: np.ndarray) -> np.ndarray:  # not on a bound with the gradient pushing out
        grad = H @ u + g
        return ~(((u <= lo) & (grad > 0)) | ((u >= hi) & (grad < 0)))

    u = np.clip(-np.linalg.solve(H, g), lo, hi)
    for _ in range(max_iterations):
        free = free_at(u)
        target = u.copy()
        if free.any():
            target[free] = -np.linalg.solve(H[np.ix_(free, free)], g[free] + H[np.ix_(free, ~free)] @ u[~free])
        step, f0 = 1.0, objective(u)
        while True:
            candidate = np.clip(u + step * (target - u), lo, hi)
            if objective(candidate) <= f0 or step < 1e-12:
                break
            step *= 0.5
        moved = float(np.max(np.abs(candidate - u)))
        u = candidate
        if moved < tolerance:
            break
    return u, free_at(u)


def _backward(
    dynamics: LinearGaussianDynamics,
    cost: QuadraticCost,
    prev: LinearGaussianPolicy | None,
    eta: float,
    limits: ActionLimits | None = None,
):
    """One backward pass at a fixed eta; returns None at the first non-PD Q_uu (with t).

    With ``limits``, the mean action at the nominal state x_bar_t minimizes Q_t inside the box (:func:`box_qp`) and
    the dimensions it leaves on a bound get no feedback (control-limited DDP): K_t's rows of the free ones are
    -Q_uu,ff^-1 Q_ux,f, k_t = u*_t - K_t x_bar_t, and V_t, v_t take that (K_t, k_t) into the general form.
    """
    T, dX, dU = dynamics.T, dynamics.dX, dynamics.dU
    dZ = dX + dU
    Qs, qs = np.empty((T, dZ, dZ)), np.empty((T, dZ))
    Vs, vs = np.empty((T + 1, dX, dX)), np.empty((T + 1, dX))
    K, k, cov = np.empty((T, dU, dX)), np.empty((T, dU)), np.empty((T, dU, dU))
    Vs[T], vs[T] = cost.C_final / eta, cost.c_final / eta
    for t in range(T - 1, -1, -1):
        Ct, ct = _augmented_step(cost.C[t], cost.c[t], prev, t, eta, dX)
        Fm, fv = dynamics.F[t], dynamics.f[t]
        V, v = Vs[t + 1], vs[t + 1]
        Q = symmetrize(Ct + Fm.T @ V @ Fm)
        q = ct + Fm.T @ (v + V @ fv)
        Quu, Qux, qu = Q[dX:, dX:], Q[dX:, :dX], q[dX:]
        try:
            L = np.linalg.cholesky(Quu)
        except np.linalg.LinAlgError:
            return None, t, float(np.min(np.linalg.eigvalsh(Quu)))
        inv_L = np.linalg.solve(L, np.eye(dU))
        Quu_inv = inv_L.T @ inv_L
        cov[t] = symmetrize(Quu_inv)
        Qs[t], qs[t] = Q, q
        if limits is None:
            K[t] = -Quu_inv @ Qux
            k[t] = -Quu_inv @ qu
            Vs[t] = symmetrize(Q[:dX, :dX] + Q[:dX, dX:] @ K[t])
            vs[t] = q[:dX] + Q[:dX, dX:] @ k[t]
            continue
        x_bar = limits.nominal[t]
        u_star, free = box_qp(Quu, Qux @ x_bar + qu, limits.low, limits.high)
        K[t] = 0.0
        if free.any():
            K[t][free] = -np.linalg.solve(Quu[np.ix_(free, free)], Qux[free])
        k[t] = u_star - K[t] @ x_bar
        Kt, kt = K[t], k[t]
        Vs[t] = symmetrize(Q[:dX, :dX] + Kt.T @ Quu @ Kt + Kt.T @ Qux + Qux.T @ Kt)
        vs[t] = q[:dX] + Kt.T @ (Quu @ kt) + Kt.T @ qu + Qux.T @ kt
    return (LinearGaussianPolicy(K, k, cov), Qs, qs, Vs, vs), None, None


def lqr(
    dynamics: LinearGaussianDynamics,
    cost: QuadraticCost,
    prev_policy: LinearGaussianPolicy | None = None,
    eta: float | None = None,
    eta_bound: float = ETA_MAX,
    limits: ActionLimits | None = None,
) -> tuple[LinearGaussianPolicy, LQRInfo]:
    """The LQG backward pass (paper eq. (14) at fixed eta; cbfinn/gps ``traj_opt_lqr_python.py``, ``backward``).

    Q_t = C~_t + F_t^T V_{t+1} F_t,  q_t = c~_t + F_t^T (v_{t+1} + V_{t+1} f_t),
    K_t = -Q_uu^-1 Q_ux,  k_t = -Q_uu^-1 q_u,  cov_t = Q_uu^-1,
    V_t = Q_xx + Q_xu K_t,  v_t = q_x + Q_xu k_t,  V_T = C_final / eta.

    Args:
        dynamics: the fitted :class:`LinearGaussianDynamics`.
        cost: the :class:`QuadraticCost` (the expansion of the task cost).
        prev_policy: p_hat of eq. (13); ``None`` gives plain LQG (the controller
            covariance is then the maximum-entropy Q_uu^-1 in the cost's units).
        eta: the multiplier of eq. (14) (> 0); the cost is divided by it.
            Defaults to 1. With ``prev_policy``, a Q_uu that is not positive
            definite raises eta by 1e-4, 2e-4, 4e-4, ... (reference) until it is.
        eta_bound: give up (raise :class:`QuuNotPositiveDefinite`) past this eta.
        limits: the box the actions run in; the mean action at the nominal states is kept inside it
            (control-limited DDP, :func:`box_qp`). None: unconstrained, the reference's pass.

    Returns:
        (policy, info): the new :class:`LinearGaussianPolicy` and an :class:`LQRInfo`.
    """
    _check_compatible(dynamics, cost, prev_policy)
    eta0 = 1.0 if eta is None else check_positive("eta", eta, 0.0)
    eta_bound = check_positive("eta_bound", eta_bound, 0.0)
    eta_used, delta = eta0, ETA_DELTA0
    while True:
        out, t_fail, min_eig = _backward(dynamics, cost, prev_policy, eta_used, limits)
        if out is not None:
            break
        if prev_policy is None:
            raise QuuNotPositiveDefinite(
                f"Q_uu is not positive definite at t={t_fail} (smallest eigenvalue {min_eig:.3e}) in plain LQG: "
                "the cost's action Hessian must be positive definite (or pass prev_policy so eta can be raised)"
            )
        log.debug(
            "Q_uu not PD at t=%d (min eig %.3e) with eta=%.3e: raising eta by %.1e", t_fail, min_eig, eta_used, delta
        )
        eta_used = eta0 + delta
        delta *= 2.0
        if eta_used >= eta_bound:
            raise QuuNotPositiveDefinite(
                f"failed to find a positive-definite Q_uu even for very large eta ({eta_used:.3e} >= eta_bound "
                f"{eta_bound:.1e}); last failure at t={t_fail}, smallest eigenvalue {min_eig:.3e}: "
                "check that the dynamics and cost are well conditioned"
            )
    policy, Qs, qs, Vs, vs = out
    return policy, LQRInfo(Q=Qs, q=qs, V=Vs, v=vs, eta=eta_used)


def forward(policy: LinearGaussianPolicy, dynamics: LinearGaussianDynamics) -> Marginals:
    """State-action marginals of ``policy`` under ``dynamics`` (the forward pass).

    mu_z = [mu_x; K mu_x + k], Sigma_z = [[S, S K^T], [K S, K S K^T + cov]];
    mu_x' = F mu_z + f, S' = F Sigma_z F^T + dyn_cov.
    """
    _check_compatible(dynamics, None, policy)
    T, dX, dU = dynamics.T, dynamics.dX, dynamics.dU
    mu, sigma = np.empty((T, dX + dU)), np.empty((T, dX + dU, dX + dU))
    mx, Sx = dynamics.x0_mean.copy(), dynamics.x0_cov.copy()
    for t in range(T):
        K = policy.K[t]
        mu[t, :dX], mu[t, dX:] = mx, K @ mx + policy.k[t]
        SK = Sx @ K.T
        sigma[t, :dX, :dX], sigma[t, :dX, dX:] = Sx, SK
        sigma[t, dX:, :dX], sigma[t, dX:, dX:] = SK.T, K @ SK + policy.cov[t]
        Fm = dynamics.F[t]
        mx = Fm @ mu[t] + dynamics.f[t]
        Sx = symmetrize(Fm @ sigma[t] @ Fm.T + dynamics.cov[t])
    return Marginals(mu, sigma, mx, Sx)


def kl_divergence(
    policy: LinearGaussianPolicy,
    prev_policy: LinearGaussianPolicy,
    dynamics: LinearGaussianDynamics,
    per_step: bool = False,
) -> float | np.ndarray:
    """Trajectory KL D_KL(p || p_hat) of eq. (13), p = (policy, dynamics), p_hat = (prev_policy, dynamics).

    Both share the dynamics and the initial state, so the trajectory KL is
    sum_t E_{x_t ~ p}[KL(p(u_t | x_t) || p_hat(u_t | x_t))], with the state
    marginals from :func:`forward` under the new ``policy``:
    1/2 [tr(P^ S) - dU + log|S^| - log|S| + (dK mu + dk)^T P^ (dK mu + dk) + tr(dK^T P^ dK Sigma_x)].

    Args:
        policy: the new controller p(u | x).
        prev_policy: the reference controller p_hat(u | x).
        dynamics: the shared dynamics (and initial-state distribution).
        per_step: return the (T,) per-step terms instead of their sum.
    """
    _check_compatible(dynamics, None, policy, prev_policy)
    marg = forward(policy, dynamics)
    dX, dU = dynamics.dX, dynamics.dU
    kl = np.empty(policy.T)
    for t in range(policy.T):
        P_hat = prev_policy.precision[t]
        dK = policy.K[t] - prev_policy.K[t]
        dk = policy.k[t] - prev_policy.k[t]
        mx, Sx = marg.mu[t, :dX], marg.sigma[t, :dX, :dX]
        dm = dK @ mx + dk
        logdet = 2 * np.sum(np.log(np.diag(prev_policy.chol[t]))) - 2 * np.sum(np.log(np.diag(policy.chol[t])))
        kl[t] = 0.5 * (
            np.trace(P_hat @ policy.cov[t]) - dU + logdet + dm @ P_hat @ dm + np.trace(dK.T @ P_hat @ dK @ Sx)
        )
    kl = np.maximum(kl, 0.0)
    return kl if per_step else float(kl.sum())


def expected_cost(policy: LinearGaussianPolicy, dynamics: LinearGaussianDynamics, cost: QuadraticCost) -> float:
    """Laplace estimate of E[sum_t cost_t] under ``policy`` and ``dynamics``.

    sum_t [const_t + 1/2 tr(Sigma_t C_t) + 1/2 mu_t^T C_t mu_t + mu_t^T c_t], plus the final-state term
    (cbfinn/gps ``python/gps/algorithm/algorithm.py``, ``_estimate_cost``); exact for a quadratic cost.
    """
    _check_compatible(dynamics, cost, policy)
    m = forward(policy, dynamics)
    total = (
        np.sum(cost.const)
        + 0.5 * np.einsum("tij,tji->", m.sigma, cost.C)
        + 0.5 * np.einsum("ti,tij,tj->", m.mu, cost.C, m.mu)
        + np.einsum("ti,ti->", m.mu, cost.c)
    )
    xm = m.x_final_mean
    total += (
        cost.const_final
        + 0.5 * np.trace(m.x_final_cov @ cost.C_final)
        + 0.5 * xm @ cost.C_final @ xm
        + xm @ cost.c_final
    )
    return float(total)


@dataclass
class ConstrainedUpdate:
    """Result of :func:`constrained_update`.

    Attributes:
        policy: the new controller p.
        eta: the multiplier reached (carry it into the next call).
        kl: D_KL(p || p_hat) reached.
        kl_target: the trust region epsilon asked for.
        converged: |kl - kl_target| < tolerance * kl_target, or the constraint is
            inactive (kl < kl_target at the smallest eta).
        constraint_active: False when even the smallest eta stays inside the trust region.
        iterations: dual iterations run.
        history: (eta, kl) of every dual iteration, for diagnosis.
        info: the :class:`LQRInfo` of the last backward pass.
    """

    policy: LinearGaussianPolicy
    eta: float
    kl: float
    kl_target: float
    converged: bool
    constraint_active: bool
    iterations: int
    history: list[tuple[float, float]] = field(default_factory=list)
    info: LQRInfo | None = None


def constrained_update(
    dynamics: LinearGaussianDynamics,
    cost: QuadraticCost,
    prev_policy: LinearGaussianPolicy,
    kl_target: float,
    eta: float = 1.0,
    min_eta: float = ETA_MIN,
    max_eta: float = ETA_MAX,
    max_iterations: int = 50,
    tolerance: float = 0.1,
    limits: ActionLimits | None = None,
) -> ConstrainedUpdate:
    """The dual search on eta of eq. (14) (paper Alg. 1 line 9, ``update_trajectory``).

    Each iteration solves the inner problem by :func:`lqr` at the current eta
    and measures the KL by :func:`kl_divergence`. Bracketing (reference): if
    KL < kl_target, eta is too large: max_eta = eta, eta = max(sqrt(min_eta max_eta), 0.1 max_eta);
    else min_eta = eta, eta = min(sqrt(min_eta max_eta), 10 min_eta). Stops when
    |KL - kl_target| < tolerance kl_target, when the constraint is inactive at
    min_eta, or after ``max_iterations``; a miss is logged (eta, KL, target)
    and reported in the result rather than raised.

    Args:
        dynamics: fitted dynamics.
        cost: quadratic cost.
        prev_policy: p_hat of eq. (13) (the linearized actor at the first
            sub-iteration, the previous controller afterwards).
        kl_target: epsilon of eq. (13), the summed trajectory KL (reference:
            base_kl_step * step_mult * T; see :class:`TrustRegion`), > 0.
        eta: starting multiplier (carry the previous call's result; reference starts at 1).
        min_eta, max_eta: the dual bracket (reference: [1e-8, 1e16]).
        max_iterations: dual iterations at most (reference: 50).
        tolerance: relative KL tolerance (reference: 0.1).
        limits: passed to :func:`lqr` (the control-limited backward pass); the KL is then measured to
            ``prev_policy`` as it runs in the box (:func:`clip_policy`).
    """
    _check_compatible(dynamics, cost, prev_policy)
    if limits is not None:
        prev_policy = clip_policy(prev_policy, limits)
    kl_target = check_positive("kl_target", kl_target, 0.0)
    min_eta = check_positive("min_eta", min_eta, 0.0)
    max_eta = check_positive("max_eta", max_eta, min_eta)
    eta = float(np.clip(check_positive("eta", eta, 0.0), min_eta, max_eta))
    max_iterations = check_int("max_iterations", max_iterations, 1)
    tolerance = check_positive("tolerance", tolerance, 0.0, 1.0)
    history: list[tuple[float, float]] = []
    policy, info, kl, active, converged = None, None, np.inf, True, False
    eta_floor = min_eta
    it = 0
    for it in range(1, max_iterations + 1):
        policy, info = lqr(dynamics, cost, prev_policy, eta, eta_bound=ETA_MAX, limits=limits)
        eta = info.eta
        kl = kl_divergence(policy, prev_policy, dynamics)
        history.append((eta, kl))
        log.debug("dual iteration %d: eta=%.4e KL=%.4e target=%.4e", it, eta, kl, kl_target)
        if abs(kl - kl_target) < tolerance * kl_target:
            converged = True
            break
        if kl < kl_target:
            if eta <= eta_floor * (1.0 + 1e-9):
                active, converged = False, True
                break
            max_eta = eta
            eta = max(np.sqrt(min_eta * max_eta), 0.1 * max_eta)
        else:
            min_eta = eta
            eta = min(np.sqrt(min_eta * max_eta), 10.0 * min_eta)
        if max_eta <= min_eta * (1.0 + 1e-9):
            log.warning(
                "constrained_update: the eta bracket collapsed at eta=%.4e with KL=%.4e, target=%.4e "
                "(the KL is not continuous in eta here: check the dynamics fit)",
                eta,
                kl,
                kl_target,
            )
            break
    if not converged:
        log.warning(
            "constrained_update did not meet the KL target after %d iterations: eta=%.4e KL=%.4e target=%.4e "
            "(bracket [%.2e, %.2e])",
            it,
            eta,
            kl,
            kl_target,
            min_eta,
            max_eta,
        )
    return ConstrainedUpdate(
        policy=policy,
        eta=eta,
        kl=kl,
        kl_target=kl_target,
        converged=converged,
        constraint_active=active,
        iterations=it,
        history=history,
        info=info,
    )


@dataclass
class TrustRegion:
    """The adaptive trust region epsilon = base_kl_step * step_mult * T (paper Sec. III; cbfinn/gps
    ``algorithm_traj_opt.py``, ``_update_step_size``).

    Attributes:
        base_kl_step: KL per time step at step_mult 1 (reference: 0.2).
        step_mult: the current multiplier (reference: starts at 1).
        min_mult, max_mult: bounds of step_mult (reference: 0.01, 10).
    """

    base_kl_step: float = 0.2
    step_mult: float = 1.0
    min_mult: float = 0.01
    max_mult: float = 10.0

    def __post_init__(self) -> None:
        check_positive("base_kl_step", self.base_kl_step, 0.0)
        check_positive("min_mult", self.min_mult, 0.0)
        check_positive("max_mult", self.max_mult, self.min_mult, inclusive_lo=True)
        check_positive("step_mult", self.step_mult, self.min_mult, self.max_mult, inclusive_lo=True)

    def kl_target(self, T: int) -> float:
        """epsilon for a horizon of T steps."""
        return self.base_kl_step * self.step_mult * T

    def adapt(self, predicted: float, actual: float) -> float:
        """Update step_mult from the predicted and actual improvement; returns the new step_mult.

        new_mult = predicted / (2 max(1e-4, predicted - actual)), clipped to
        [0.1, 5]; step_mult = clip(new_mult step_mult, min_mult, max_mult).
        The trust region grows when the model's prediction came true and
        shrinks when the actual improvement fell short of it.
        """
        new_mult = predicted / (2.0 * max(1e-4, predicted - actual))
        new_mult = float(np.clip(new_mult, 0.1, 5.0))
        self.step_mult = float(np.clip(new_mult * self.step_mult, self.min_mult, self.max_mult))
        return self.step_mult


def improvement(
    prev_policy: LinearGaussianPolicy,
    new_policy: LinearGaussianPolicy,
    prev_dynamics: LinearGaussianDynamics,
    prev_cost: QuadraticCost,
    new_dynamics: LinearGaussianDynamics,
    new_cost: QuadraticCost,
) -> tuple[float, float]:
    """Predicted and actual improvement of an update, from Laplace estimates (:func:`expected_cost`).

    predicted = L(prev_policy, prev_dynamics) - L(new_policy, prev_dynamics) (what the model promised);
    actual = L(prev_policy, prev_dynamics) - L(new_policy, new_dynamics) (refit on the new samples).

    Args:
        prev_policy: the controller that produced the previous samples.
        new_policy: the controller computed from them and executed since.
        prev_dynamics, prev_cost: fitted to / expanded at the previous samples.
        new_dynamics, new_cost: fitted to / expanded at the new samples.
    """
    before = expected_cost(prev_policy, prev_dynamics, prev_cost)
    predicted = before - expected_cost(new_policy, prev_dynamics, prev_cost)
    actual = before - expected_cost(new_policy, new_dynamics, new_cost)
    return predicted, actual
