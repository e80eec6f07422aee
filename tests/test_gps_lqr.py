"""Known answers for the LQG backward pass, the KL, the dual on eta and the trust region (gddpg.gps.lqr)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from _gps_lq import lq_problem, random_pd, random_policy, random_system

from gddpg.gps import (
    ActionLimits,
    LinearGaussianDynamics,
    LinearGaussianPolicy,
    QuadraticCost,
    QuuNotPositiveDefinite,
    TrustRegion,
    box_qp,
    clip_policy,
    constrained_update,
    expected_cost,
    forward,
    kl_divergence,
    lqr,
)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lqr_matches_dare_gain_at_early_steps(seed):
    rng = np.random.default_rng(seed)
    dX, dU, T = 4, 2, 300
    A, B = random_system(rng, dX, dU, radius=1.2)  # open-loop unstable
    Q, R = random_pd(rng, dX), random_pd(rng, dU)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K_inf = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    dyn = LinearGaussianDynamics.time_invariant(A, B, T)
    policy, info = lqr(dyn, QuadraticCost.time_invariant(Q, R, T))
    for t in (0, 10, 50):
        np.testing.assert_allclose(policy.K[t], K_inf, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(info.V[t], P, rtol=1e-7, atol=1e-8)  # V_t -> the Riccati solution (1/2 x^T P x)
    np.testing.assert_allclose(policy.k[0], 0.0, atol=1e-10)
    np.testing.assert_allclose(
        policy.cov[0], np.linalg.inv(R + B.T @ P @ B), rtol=1e-7
    )  # max-entropy covariance Q_uu^-1
    assert info.eta == 1.0


def test_lqr_non_pd_quu_plain_raises():
    rng = np.random.default_rng(0)
    A, B = random_system(rng, 3, 2)
    cost = QuadraticCost.time_invariant(np.eye(3), -np.eye(2), 5)
    with pytest.raises(QuuNotPositiveDefinite, match="not positive definite at t="):
        lqr(LinearGaussianDynamics.time_invariant(A, B, 5), cost)


def test_lqr_non_pd_quu_raises_eta_then_errors_past_bound():
    rng = np.random.default_rng(0)
    A, B = random_system(rng, 3, 2, radius=0.5)
    dyn = LinearGaussianDynamics.time_invariant(A, B, 5)
    prev = LinearGaussianPolicy.constant(5, 3, 2, 1.0)  # precision I
    cost = QuadraticCost.time_invariant(np.zeros((3, 3)), -0.5 * np.eye(2), 5)  # C_uu / eta + P is PD iff eta > 0.5
    policy, info = lqr(dyn, cost, prev, eta=0.1)
    assert info.eta > 0.5 and np.all(np.isfinite(policy.K))
    # eta rises 0.1 + 1e-4 * 2^j: the first one past 0.5 is 0.1 + 1e-4 * 2^12
    assert info.eta == pytest.approx(0.1 + 1e-4 * 2**12)
    with pytest.raises(QuuNotPositiveDefinite, match=r"very large eta .*eta_bound"):
        lqr(dyn, cost, prev, eta=0.1, eta_bound=0.3)


def test_lqr_large_eta_returns_prev_policy_and_small_eta_the_lqr_gains():
    rng = np.random.default_rng(4)
    T = 10
    dyn, cost = lq_problem(rng, T=T)
    prev = random_policy(rng, T, 4, 2)
    close, _ = lqr(dyn, cost, prev, eta=1e9)  # the KL term dominates: p -> p_hat
    np.testing.assert_allclose(close.K, prev.K, atol=1e-6)
    np.testing.assert_allclose(close.k, prev.k, atol=1e-6)
    np.testing.assert_allclose(close.cov, prev.cov, rtol=1e-6)
    far, _ = lqr(
        dyn, cost, prev, eta=1e-9
    )  # the cost dominates: the mean gains are plain LQR's, the covariance eta Q_uu^-1
    opt, _ = lqr(dyn, cost)
    np.testing.assert_allclose(far.K, opt.K, atol=1e-5)
    np.testing.assert_allclose(far.k, opt.k, atol=1e-5)
    np.testing.assert_allclose(far.cov / 1e-9, opt.cov, rtol=1e-4)


def test_lqr_rejects_bad_input():
    rng = np.random.default_rng(0)
    dyn, cost = lq_problem(rng, T=5)
    with pytest.raises(ValueError, match="eta must be"):
        lqr(dyn, cost, eta=-1.0)
    with pytest.raises(ValueError, match="cost has"):
        lqr(dyn, QuadraticCost.time_invariant(np.eye(4), np.eye(2), 6))


def test_kl_divergence_matches_monte_carlo():
    rng = np.random.default_rng(3)
    dyn, _ = lq_problem(rng, T=10, dX=3, dU=2, noise=0.05)
    p, p_hat = random_policy(rng, 10, 3, 2), random_policy(rng, 10, 3, 2)
    kl = kl_divergence(p, p_hat, dyn)
    X, U = dyn.sample(p, 40000, np.random.default_rng(4))
    log_ratio = p.log_prob(X, U) - p_hat.log_prob(X, U)  # dynamics terms cancel
    mc, se = log_ratio.mean(), log_ratio.std() / np.sqrt(log_ratio.size)
    assert abs(kl - mc) < 4 * se + 1e-3 * kl, (kl, mc, se)
    assert kl_divergence(p, p, dyn) == pytest.approx(0.0, abs=1e-9)


def test_expected_cost_matches_monte_carlo():
    rng = np.random.default_rng(5)
    dyn, cost = lq_problem(rng, T=10, dX=3, dU=2, noise=0.05)
    p = random_policy(rng, 10, 3, 2)
    X, U = dyn.sample(p, 40000, np.random.default_rng(6))
    total = cost.evaluate(X, U).sum(axis=1)
    assert expected_cost(p, dyn, cost) == pytest.approx(total.mean(), abs=4 * total.std() / np.sqrt(total.size))


@pytest.mark.parametrize("kl_step", [0.05, 0.5, 2.0])
def test_constrained_update_meets_kl_target(kl_step):
    rng = np.random.default_rng(7)
    T = 20
    dyn, cost = lq_problem(rng, T=T)
    prev = LinearGaussianPolicy.constant(T, 4, 2, 1.0)
    target = kl_step * T
    res = constrained_update(dyn, cost, prev, target)
    assert res.converged and res.constraint_active
    assert abs(res.kl - target) < 0.1 * target, res.history
    assert kl_divergence(res.policy, prev, dyn) == pytest.approx(res.kl)
    # the update improves the expected cost
    assert expected_cost(res.policy, dyn, cost) < expected_cost(prev, dyn, cost)


def test_repeated_constrained_updates_converge_to_lqr_optimum():
    rng = np.random.default_rng(8)
    T = 15
    dyn, cost = lq_problem(rng, T=T)
    opt, _ = lqr(dyn, cost)
    policy, eta = LinearGaussianPolicy.constant(T, 4, 2, 1.0), 1.0
    costs = []
    for _ in range(40):
        res = constrained_update(dyn, cost, policy, 0.5 * T, eta=eta)
        policy, eta = res.policy, res.eta
        costs.append(expected_cost(policy, dyn, cost))
    assert np.all(np.diff(costs) < 1e-9)  # monotone improvement
    np.testing.assert_allclose(policy.K, opt.K, atol=1e-3)
    np.testing.assert_allclose(policy.k, opt.k, atol=1e-3)
    # the covariance shrinks: the limit is the deterministic LQR optimum
    assert np.max(np.linalg.eigvalsh(policy.cov)) < 1e-2


def test_constrained_update_inactive_constraint_is_reported():
    rng = np.random.default_rng(9)
    dyn, cost = lq_problem(rng, T=5)
    prev, _ = lqr(dyn, cost)
    # even the smallest eta (an almost deterministic LQR controller) stays inside a huge trust region
    res = constrained_update(dyn, cost, prev, kl_target=1e4, max_iterations=60)
    assert res.converged and not res.constraint_active
    assert res.eta == pytest.approx(1e-8) and res.kl < 1e4


def test_constrained_update_rejects_bad_target():
    rng = np.random.default_rng(0)
    dyn, cost = lq_problem(rng, T=5)
    with pytest.raises(ValueError, match="kl_target must be"):
        constrained_update(dyn, cost, LinearGaussianPolicy.constant(5, 4, 2, 1.0), 0.0)


def test_constrained_update_logs_miss(caplog):
    rng = np.random.default_rng(0)
    dyn, cost = lq_problem(rng, T=5)
    with caplog.at_level("WARNING", logger="gddpg.gps.lqr"):
        res = constrained_update(dyn, cost, LinearGaussianPolicy.constant(5, 4, 2, 1.0), 1.0, max_iterations=1, eta=1e6)
    assert not res.converged
    assert "eta=" in caplog.text and "KL=" in caplog.text and "target=" in caplog.text


def test_trust_region_adaptation():
    tr = TrustRegion()
    assert tr.kl_target(100) == pytest.approx(20.0)
    assert tr.adapt(1.0, 1.0) == pytest.approx(5.0)  # prediction came true: grow, clipped at x5
    tr = TrustRegion()
    assert tr.adapt(1.0, 0.0) == pytest.approx(0.5)  # half the promised improvement
    tr = TrustRegion()
    assert tr.adapt(1.0, -1.0) == pytest.approx(0.25)  # got worse
    tr = TrustRegion(step_mult=0.02)
    assert tr.adapt(1.0, -1e9) == pytest.approx(0.01)  # clipped to [0.1, 5] then to min_mult
    with pytest.raises(ValueError, match="step_mult must be"):
        TrustRegion(step_mult=20.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_box_qp_matches_scipys_bounded_minimizer(seed):
    rng = np.random.default_rng(seed)
    n = 6
    H, g = random_pd(rng, n, 0.2), 3.0 * rng.standard_normal(n)
    lo, hi = -rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
    u, free = box_qp(H, g, lo, hi)
    ref = scipy.optimize.minimize(
        lambda v: 0.5 * v @ H @ v + g @ v,
        np.zeros(n),
        jac=lambda v: H @ v + g,
        bounds=list(zip(lo, hi)),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    np.testing.assert_allclose(u, ref.x, atol=1e-6)
    assert not free.all()  # the box binds in these problems
    assert np.all((u[~free] == lo[~free]) | (u[~free] == hi[~free]))


def test_control_limited_lqr_with_a_box_that_never_binds_is_lqr():
    rng = np.random.default_rng(0)
    dyn, cost = lq_problem(rng, T=15)
    plain, _ = lqr(dyn, cost)
    wide = ActionLimits(np.full(2, -1e6), np.full(2, 1e6), rng.standard_normal((15, 4)))
    limited, _ = lqr(dyn, cost, limits=wide)
    np.testing.assert_allclose(limited.K, plain.K, atol=1e-9)
    np.testing.assert_allclose(limited.k, plain.k, atol=1e-9)


def test_control_limited_passes_converge_to_the_box_constrained_optimum():
    """On a deterministic linear system the trajectory problem with a box on the actions is a convex QP: passes of
    control-limited DDP, each from the last pass's trajectory, reach its solution (scipy's bounded minimizer)."""
    rng = np.random.default_rng(3)
    T, dX, dU = 10, 3, 2
    A, B = random_system(rng, dX, dU, radius=1.05)
    c = 0.1 * rng.standard_normal(dX)
    x0 = 2.0 * rng.standard_normal(dX)
    dyn = LinearGaussianDynamics.time_invariant(A, B, T, c=c, cov=1e-12 * np.eye(dX), x0_mean=x0)
    Q, R = random_pd(rng, dX), random_pd(rng, dU, 0.2)
    cost = QuadraticCost.time_invariant(Q, R, T, Q_final=random_pd(rng, dX))
    lo, hi = np.full(dU, -0.4), np.full(dU, 0.4)

    def rollout(actions):
        xs = [x0]
        for t in range(T):
            xs.append(A @ xs[-1] + B @ actions[t] + c)
        return np.array(xs)

    def total_cost(flat):
        u = flat.reshape(T, dU)
        xs = rollout(u)
        z = np.concatenate([xs[:-1], u], axis=1)
        running = sum(0.5 * z[t] @ cost.C[t] @ z[t] + cost.c[t] @ z[t] for t in range(T))
        return running + 0.5 * xs[-1] @ cost.C_final @ xs[-1] + cost.c_final @ xs[-1]

    actions = np.zeros((T, dU))
    for _ in range(30):
        xs = rollout(actions)
        policy, _ = lqr(dyn, cost, limits=ActionLimits(lo, hi, xs[:-1]))
        new = np.empty_like(actions)
        x = x0
        for t in range(T):
            new[t] = np.clip(policy.K[t] @ x + policy.k[t], lo, hi)
            x = A @ x + B @ new[t] + c
        if np.max(np.abs(new - actions)) < 1e-10:
            break
        actions = new
    ref = scipy.optimize.minimize(
        total_cost,
        np.zeros(T * dU),
        bounds=[(-0.4, 0.4)] * (T * dU),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-10},
    )
    assert np.any(np.isclose(np.abs(ref.x), 0.4))  # the box binds at the optimum
    np.testing.assert_allclose(actions.reshape(-1), ref.x, atol=1e-4)
    assert total_cost(actions.reshape(-1)) <= ref.fun + 1e-8


def test_clip_policy_holds_a_mean_past_the_box_at_its_bound_without_feedback():
    rng = np.random.default_rng(0)
    T, dX, dU = 5, 4, 2
    policy = random_policy(rng, T, dX, dU, scale=1.0)
    limits = ActionLimits(np.full(dU, -1.0), np.full(dU, 1.0), rng.standard_normal((T, dX)))
    clipped = clip_policy(policy, limits)
    mean = np.einsum("tux,tx->tu", policy.K, limits.nominal) + policy.k
    new_mean = np.einsum("tux,tx->tu", clipped.K, limits.nominal) + clipped.k
    outside = np.abs(mean) > 1.0
    assert outside.any() and (~outside).any()
    np.testing.assert_allclose(new_mean, np.clip(mean, -1.0, 1.0), atol=1e-12)
    assert np.all(clipped.K[outside] == 0.0)
    np.testing.assert_array_equal(clipped.K[~outside], policy.K[~outside])
    np.testing.assert_array_equal(clipped.cov, policy.cov)


def test_a_control_limited_update_comes_near_the_kl_target_from_a_reference_outside_the_box():
    """The KL to the reference as it runs in the box can be closed (at a large eta the update is that reference);
    the clamped set changes with eta, so the KL jumps and the dual search may stop within a factor of the target."""
    rng = np.random.default_rng(1)
    dyn, cost = lq_problem(rng, T=20)
    prev = random_policy(rng, 20, 4, 2, scale=1.0)  # means up to about 3, the box is +-0.5
    nominal = forward(prev, dyn).mu[:, :4]
    limits = ActionLimits(np.full(2, -0.5), np.full(2, 0.5), nominal)
    res = constrained_update(dyn, cost, prev, kl_target=2.0, limits=limits)
    assert 1.0 <= res.kl <= 4.0
    mean = np.einsum("tux,tx->tu", res.policy.K, nominal) + res.policy.k
    assert np.all(np.abs(mean) <= 0.5 + 1e-9)
