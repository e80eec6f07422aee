"""Q-values for the critic's supervision, Q_i^to of the paper's eq. (15).

Guided-DDPG trains the critic towards Q^to on the semi-supervisor's samples
(s_i, a_i) in replay buffer R_1 (Alg. 1 line 11: after the N_trajopt
sub-iterations, rollouts of the final controller p go to R_1). Two estimates
are provided:

``"quadratic"`` (the default, and what guided-DDPG here uses):
    the quadratic Q-function of the trajectory controller p under the fitted
    linear-Gaussian dynamics and the quadratic cost, from a *plain*
    (un-augmented: no 1/eta, no KL terms) backward pass, evaluated at each
    sample. ``policy=p`` evaluates p itself (the controller whose actions the
    actor imitates through eq. (16) and whose samples fill R_1); ``policy=None``
    uses the plain LQG optimum instead (optimistic: its greedy controller
    leaves the trust region in which the fitted model holds, which is why
    eq. (13) constrains it). Why quadratic rather than Monte Carlo: it averages
    over the noise analytically (one rollout per start gives a high-variance
    return), it is defined for every time step from the same few samples GPS
    already fits, and it is what the semi-supervisor "believes", which is the
    guidance the paper's critic is meant to receive before its own TD
    estimates become reliable. Its bias is the model's: where the fitted
    dynamics is poor (contact), it is wrong.

``"monte_carlo"``:
    discounted returns sum_k gamma^(k-t) r_k of the executed samples,
    truncated at the horizon: unbiased for the real env, no model, but noisy
    and short-sighted near the end of the horizon.

Reward scale. The critic learns E[sum_k gamma^(k-t) r_k] with
r_t = -(1e-4 ||u_t|| + point_cost(x_{t+1})), while GPS's cost_t charges
point_cost(x_t) (see :mod:`gddpg.gps.cost`). The quadratic estimate is
therefore computed by a reward-aligned backward pass that charges each state
cost to the step that leads into it:
G_t(x, u) = a_t(x, u) + E[s_{t+1}(x') + gamma W_{t+1}(x')], W_t(x) = E_{u ~ p}[G_t(x, u)],
where s_t is the state part and a_t the action part of cost_t (s_T the final
cost), and Q^to_t = -G_t. With gamma = 1 this is the LQG Q-function minus
s_t(x). The cost is the smoothed one (each norm sqrt(d^2 + alpha), alpha =
1e-6 by default in :class:`gddpg.gps.cost.AssemblyCost`), so Q^to is below the
env's unsmoothed return by at most sqrt(alpha) (1 mm) per point and step.
"""

from __future__ import annotations

import logging

import numpy as np

from gddpg.gps.cost import QuadraticCost
from gddpg.gps.dynamics import LinearGaussianDynamics
from gddpg.gps.gaussian import symmetrize
from gddpg.gps.lqr import QuuNotPositiveDefinite, _check_compatible
from gddpg.gps.policy import LinearGaussianPolicy
from gddpg.validation import check_array, check_positive

METHODS = ("quadratic", "monte_carlo")
MISMATCH_WARNING = 0.5  # warn when the quadratic Q at t=0 strays this far (relative) from the Monte Carlo returns

log = logging.getLogger(__name__)


def reward_q_function(
    dynamics: LinearGaussianDynamics,
    cost: QuadraticCost,
    policy: LinearGaussianPolicy | None = None,
    discount: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadratic Q^to_t(z) = -G_t(z) in the critic's reward scale (see the module docstring).

    Args:
        dynamics: fitted dynamics.
        cost: quadratic cost (its ``action_const`` splits the constant into state and action parts).
        policy: the controller to evaluate; ``None`` for the plain LQG optimum.
        discount: gamma in (0, 1].

    Returns:
        (H, g, c0) of shapes (T, dZ, dZ), (T, dZ), (T,): Q^to_t(z) = -(1/2 z^T H_t z + g_t^T z + c0_t).
    """
    _check_compatible(dynamics, cost, policy)
    gamma = check_positive("discount", discount, 0.0, 1.0)
    T, dX, dU = dynamics.T, dynamics.dX, dynamics.dU
    dZ = dX + dU
    H, g, c0 = np.empty((T, dZ, dZ)), np.empty((T, dZ)), np.empty(T)
    # M_{t+1}(x') = s_{t+1}(x') + gamma W_{t+1}(x'), starting from the final cost
    MH, Mg, Mc = cost.C_final.copy(), cost.c_final.copy(), cost.const_final
    for t in range(T - 1, -1, -1):
        Fm, fv = dynamics.F[t], dynamics.f[t]
        # action part a_t: cost_t without its state-only block and state constant
        aH = cost.C[t].copy()
        aH[:dX, :dX] = 0.0
        ag = cost.c[t].copy()
        ag[:dX] = 0.0
        Ht = symmetrize(aH + Fm.T @ MH @ Fm)
        gt = ag + Fm.T @ (MH @ fv + Mg)
        ct = cost.action_const[t] + 0.5 * fv @ MH @ fv + Mg @ fv + Mc + 0.5 * np.trace(MH @ dynamics.cov[t])
        H[t], g[t], c0[t] = Ht, gt, ct
        if policy is None:
            Huu = Ht[dX:, dX:]
            try:
                np.linalg.cholesky(Huu)
            except np.linalg.LinAlgError as e:
                raise QuuNotPositiveDefinite(
                    f"Q_uu of the plain backward pass is not positive definite at t={t} "
                    f"(smallest eigenvalue {np.min(np.linalg.eigvalsh(Huu)):.3e}); "
                    "pass policy= to evaluate a controller instead"
                ) from e
            K = -np.linalg.solve(Huu, Ht[dX:, :dX])
            k = -np.linalg.solve(Huu, gt[dX:])
            S = np.zeros((dU, dU))
        else:
            K, k, S = policy.K[t], policy.k[t], policy.cov[t]
        L = np.vstack([np.eye(dX), K])
        lv = np.concatenate([np.zeros(dX), k])
        WH = symmetrize(L.T @ Ht @ L)
        Wg = L.T @ (Ht @ lv + gt)
        Wc = 0.5 * lv @ Ht @ lv + gt @ lv + ct + 0.5 * np.trace(Ht[dX:, dX:] @ S)
        # s_t: state part of cost_t
        MH = cost.C[t][:dX, :dX] + gamma * WH
        Mg = cost.c[t][:dX] + gamma * Wg
        Mc = cost.const[t] - cost.action_const[t] + gamma * Wc
    return H, g, c0


def quadratic_q_values(
    X: np.ndarray,
    U: np.ndarray,
    dynamics: LinearGaussianDynamics,
    cost: QuadraticCost,
    policy: LinearGaussianPolicy | None = None,
    discount: float = 1.0,
) -> np.ndarray:
    """Q^to_t(x_t, u_t) of :func:`reward_q_function` at samples X (N, T+1 or T, dX), U (N, T, dU); shape (N, T)."""
    X = check_array("X", X, 3)
    U = check_array("U", U, 3, (X.shape[0], dynamics.T, dynamics.dU))
    H, g, c0 = reward_q_function(dynamics, cost, policy, discount)
    Z = np.concatenate([X[:, : dynamics.T], U], axis=2)
    return -(0.5 * np.einsum("nti,tij,ntj->nt", Z, H, Z) + np.einsum("nti,ti->nt", Z, g) + c0)


def monte_carlo_q_values(rewards: np.ndarray, discount: float = 1.0, stationary_tail: bool = False) -> np.ndarray:
    """Discounted returns sum_{k >= t} gamma^(k-t) r_k of each sample; (N, T) -> (N, T).

    Args:
        rewards: (N, T) rewards.
        discount: gamma in (0, 1].
        stationary_tail: continue each sample's last reward forever after the
            horizon (adds gamma^(T-t) r_{T-1} / (1 - gamma); needs gamma < 1),
            the value :func:`gddpg.guided.stationary_tail` gives the quadratic Q;
            False truncates at the horizon.
    """
    R = check_array("rewards", rewards, 2)
    gamma = check_positive("discount", discount, 0.0, 1.0)
    if stationary_tail and gamma >= 1.0:
        raise ValueError("stationary_tail needs discount < 1")
    out = np.empty_like(R)
    acc = R[:, -1] / (1.0 - gamma) if stationary_tail else np.zeros(R.shape[0])  # the value at T of r_{T-1} forever
    for t in range(R.shape[1] - 1, -1, -1):
        acc = R[:, t] + gamma * acc
        out[:, t] = acc
    return out


def supervision_q_values(
    samples,
    method: str = "quadratic",
    dynamics: LinearGaussianDynamics | None = None,
    cost: QuadraticCost | None = None,
    policy: LinearGaussianPolicy | None = None,
    discount: float = 0.99,
    stationary_tail: bool = False,
) -> np.ndarray:
    """Q_i^to of eq. (15) for every (s_t, a_t) of ``samples``; shape (N, T).

    With ``method="quadratic"``, the mean over samples of Q^to at t=0 is
    compared with the mean Monte Carlo return, and a warning is logged
    (both values) when they differ by more than 50%: the fitted model does
    not explain its own samples (typically contact), and its Q is not worth
    supervising a critic with.

    Args:
        samples: a :class:`gddpg.gps.trajopt.Samples` (X, U, R).
        method: "quadratic" (default; needs ``dynamics`` and ``cost``) or "monte_carlo".
        dynamics: fitted to the samples (quadratic only).
        cost: expanded at the samples (quadratic only).
        policy: the controller that produced the samples (quadratic only; ``None`` for the plain LQG optimum).
        discount: the critic's gamma in (0, 1].
        stationary_tail: the Monte Carlo values (the method, and the t=0
            comparison) continue the last reward after the horizon; pass True
            when ``cost`` charges its final term as a stationary tail.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    if method == "monte_carlo":
        return monte_carlo_q_values(samples.R, discount, stationary_tail)
    if dynamics is None or cost is None:
        raise ValueError(
            "method='quadratic' needs dynamics= (fit_dynamics on the samples) and cost= (expanded at the samples)"
        )
    q = quadratic_q_values(samples.X, samples.U, dynamics, cost, policy, discount)
    mc0 = float(monte_carlo_q_values(samples.R, discount, stationary_tail)[:, 0].mean())
    q0 = float(q[:, 0].mean())
    if abs(q0 - mc0) > MISMATCH_WARNING * max(abs(mc0), 1e-12):
        log.warning(
            "quadratic Q at t=0 (mean %.4g) differs from the Monte Carlo return (mean %.4g) by more than %.0f%%: "
            "the fitted dynamics does not explain its samples",
            q0,
            mc0,
            100 * MISMATCH_WARNING,
        )
    return q


ABSURD_Q_FACTOR = 100.0  # a Q^to this many times beyond the largest Monte Carlo value of its samples is rejected


def closed_loop_growth(dynamics: LinearGaussianDynamics, policy: LinearGaussianPolicy) -> tuple[float, int]:
    """Largest spectral radius over t of the fitted closed loop A_t + B_t K_t, and its t.

    A quadratic value function propagated through the closed loop grows like
    the product of these matrices squared; a radius well above 1 at many
    steps makes the backward pass of :func:`reward_q_function` explode.

    Args:
        dynamics: fitted dynamics (F_t = [A_t, B_t]).
        policy: the controller (gains K_t).
    """
    dX = dynamics.dX
    radii = [
        float(np.max(np.abs(np.linalg.eigvals(dynamics.F[t][:, :dX] + dynamics.F[t][:, dX:] @ policy.K[t]))))
        for t in range(dynamics.T)
    ]
    t = int(np.argmax(radii))
    return radii[t], t


def implausible_supervision(
    q: np.ndarray,
    rewards: np.ndarray,
    gamma: float,
    dynamics: LinearGaussianDynamics | None = None,
    policy: LinearGaussianPolicy | None = None,
) -> str | None:
    """Why the supervision values ``q`` (N, T) cannot be used, or None when they can.

    Rejected: a non-finite value, or one more than :data:`ABSURD_Q_FACTOR`
    times the largest magnitude of the samples' own discounted returns (with
    the stationary tail; at least 1). A fitted quadratic Q can grow
    geometrically over the horizon, far beyond any real return and beyond
    what the float32 buffer holds. The cause is named in the message when
    ``dynamics`` and ``policy`` are given: the closed loop of the final
    controller's gains under the model fitted to its 5 samples.

    Args:
        q: the values, (N, T).
        rewards: the samples' rewards, (N, T).
        gamma: the critic's discount (< 1).
        dynamics, policy: for the diagnosis (optional).
    """
    q = np.asarray(q, float)
    mc = monte_carlo_q_values(np.asarray(rewards, float), gamma, stationary_tail=gamma < 1.0)
    bound = ABSURD_Q_FACTOR * max(1.0, float(np.max(np.abs(mc))))
    finite = np.isfinite(q)
    if finite.all() and float(np.max(np.abs(q))) <= bound:
        return None
    worst = float(q[finite][np.argmax(np.abs(q[finite]))]) if finite.any() else float("nan")
    what = (
        f"{int((~finite).sum())} non-finite Q^to values"
        if not finite.all()
        else f"Q^to reached {worst:.3g}, beyond {ABSURD_Q_FACTOR:g} x the largest Monte Carlo value "
        f"{bound / ABSURD_Q_FACTOR:.3g}"
    )
    why = ""
    if dynamics is not None and policy is not None:
        try:
            radius, t = closed_loop_growth(dynamics, policy)
            why = (
                f" (the fitted closed loop A_t + B_t K_t has spectral radius up to {radius:.3g}, at t={t}: "
                "the model does not hold the final controller's gains)"
            )
        except np.linalg.LinAlgError:
            why = ""
    return what + why
