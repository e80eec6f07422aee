"""The semi-supervisor on lego-2x2: cost expansion, sampling, and the iLQG loop lowering the cost
(gddpg.gps.trajopt).
"""

from __future__ import annotations

import numpy as np
import pytest

import gddpg
from gddpg.gps import (
    AssemblyCost,
    LinearGaussianPolicy,
    TrajectoryOptimizer,
    fit_dynamics,
    quadratic_q_values,
    sample_data,
    supervision_q_values,
)
from gddpg.sim.cost import ACTION_WEIGHT
from gddpg.sim.layout import STATE_POINT_ERRORS

INIT_VAR = {"cartesian": 0.04, "torque": 1e-5}  # normalized action units^2: ~1 mm spread of the part over the horizon
PAPER = AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT)  # the assembly env's cost, smoothed


@pytest.fixture(scope="module")
def cartesian_samples():
    env = gddpg.make_env("lego-2x2", action_mode="cartesian", horizon=20)
    policy = LinearGaussianPolicy.constant(20, 27, 3, INIT_VAR["cartesian"])
    return env, policy, sample_data(env, policy, 4, np.random.default_rng(0))


def test_sample_data_shapes_and_cost_alignment(cartesian_samples):
    env, _, s = cartesian_samples
    assert s.X.shape == (4, 21, 27) and s.U.shape == (4, 20, 3) and s.obs.shape == (4, 21, 30) and s.R.shape == (4, 20)
    assert np.all(np.abs(s.U) <= 1.0)
    cm = PAPER
    per_step = cm.evaluate(s.X, s.U)
    # sum_t cost_t = -(return) + point_cost(x_0), up to the smoothing (at most sqrt(alpha) per point and step, plus the
    # action norm's)
    gap = per_step.sum(axis=1) - cm.state_cost(s.X[:, 0]) + s.returns
    assert np.all(gap >= 0) and np.all(gap <= 20 * (3 + 1e-4) * np.sqrt(cm.alpha) + 1e-12)


def test_assembly_cost_expansion_is_a_second_order_model(cartesian_samples):
    _, _, s = cartesian_samples
    cm = PAPER
    X, U = s.X[:1], s.U[:1]
    q = cm.expand(X, U)
    np.testing.assert_allclose(q.evaluate(X, U), cm.evaluate(X, U), rtol=1e-10)  # exact at the expansion point
    assert q.action_const.shape == (20,) and np.all(q.action_const != 0)
    rng = np.random.default_rng(1)
    for h in (1e-4, 2e-5):  # error of the model shrinks like h^3
        dX, dU = h * rng.standard_normal(X.shape), h * 100 * rng.standard_normal(U.shape)
        err = np.abs(q.evaluate(X + dX, U + dU) - cm.evaluate(X + dX, U + dU)).max()
        assert err < 1e-3 * h
    # the point cost depends only on the point errors, the action cost only on u
    assert np.all(q.C[:, :12, :] == 0) and np.all(q.C[:, 21:27, :] == 0) and np.all(q.C[:, 12:21, 27:] == 0)


def test_quadratic_supervision_q_on_env_samples(cartesian_samples):
    _, policy, s = cartesian_samples
    dyn = fit_dynamics(s.X, s.U)
    cost = PAPER.expand(s.X, s.U)
    q = supervision_q_values(s, "quadratic", dyn, cost, policy, discount=1.0)
    mc = supervision_q_values(s, "monte_carlo", discount=1.0)
    assert q.shape == mc.shape == (4, 20)
    assert np.all(q < 0) and np.all(mc < 0)  # costs are positive
    # the fitted model explains its own samples: Q^to at t=0 is within 10% of the realized return
    np.testing.assert_allclose(q[:, 0].mean(), mc[:, 0].mean(), rtol=0.1)
    np.testing.assert_allclose(q, quadratic_q_values(s.X, s.U, dyn, cost, policy, 1.0))


def test_quadratic_supervision_warns_when_model_does_not_explain_samples(cartesian_samples, caplog):
    _, policy, s = cartesian_samples
    dyn = fit_dynamics(s.X, s.U)
    dyn.f[:, 12:21] += 0.01  # a model that drifts 1 cm per step away from the samples
    with caplog.at_level("WARNING", logger="gddpg.gps.supervision"):
        supervision_q_values(s, "quadratic", dyn, PAPER.expand(s.X, s.U), policy, discount=1.0)
    assert "differs from the Monte Carlo return" in caplog.text


@pytest.mark.parametrize("mode", ["cartesian", "torque"])
def test_trajectory_optimization_lowers_cost_on_lego(mode):
    env = gddpg.make_env("lego-2x2", action_mode=mode, horizon=30)
    opt = TrajectoryOptimizer(env, PAPER, init_var=INIT_VAR[mode], n_samples=5, seed=0)
    logs = opt.run(3)
    costs = [entry.sample_cost for entry in logs]
    assert costs[2] < 0.9 * costs[0], [str(e) for e in logs]
    assert all(abs(e.kl - e.kl_target) < 0.1 * e.kl_target for e in logs), [str(e) for e in logs]
    assert logs[1].predicted_improvement is not None and logs[0].predicted_improvement is None
    assert opt.policy.T == 30 and np.all(np.isfinite(opt.policy.K))


def test_trajectory_optimizer_rejects_bad_options():
    env = gddpg.make_env("lego-2x2", action_mode="cartesian", horizon=5)
    with pytest.raises(ValueError, match="n_samples must be"):
        TrajectoryOptimizer(env, PAPER, n_samples=1)
    with pytest.raises(ValueError, match="init_var must be"):
        TrajectoryOptimizer(env, PAPER, init_var=0.0)
    with pytest.raises(ValueError, match="n must be"):
        sample_data(env, LinearGaussianPolicy.constant(5, 27, 3, 0.01), 0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="terminated before its horizon"):
        sample_data(
            gddpg.make_env(
                "lego-2x2", action_mode="cartesian", horizon=40, terminate_on_success=True, start_radius=0.0
            ),
            _Seat(),
            1,
            np.random.default_rng(0),
        )


class _Seat:
    """Pushes straight down at full speed: seats the part from the centred start within the horizon."""

    def act(self, t, x, obs, rng):
        return np.array([0.0, 0.0, -1.0])


def test_guided_first_subiteration_with_linearized_actor():
    """Issue 6's path: sample a deterministic actor with exploration noise, linearize it, update against it (Alg. 1
    lines 6-9).
    """
    from gddpg.gps import ActorController, kl_divergence, linearize_policy

    T = 20
    env = gddpg.make_env("lego-2x2", action_mode="cartesian", horizon=T)

    def actor(obs):  # move towards the nominal hole's axis and down: a linear function of the observation
        return np.array([-0.5 * obs[0], -0.5 * obs[1], -0.3])

    noise = 0.01 * np.eye(3)
    s = sample_data(env, ActorController(actor, noise), 5, np.random.default_rng(0))
    pi = np.array([[actor(o) for o in obs[:T]] for obs in s.obs])  # the actor's mean at each sampled observation
    lin = linearize_policy(s.X[:, :T], pi, noise)
    mean = np.einsum("tij,ntj->nti", lin.K, s.X[:, :T]) + lin.k
    assert np.abs(mean - pi).max() < 0.05 * np.abs(pi).max()  # the actor is linear in the state: the fit reproduces it
    assert np.all(np.linalg.eigvalsh(lin.cov - noise) > -1e-12)
    opt = TrajectoryOptimizer(env, PAPER, n_samples=5, seed=0)
    entry = opt.update(s, reference=lin, adapt=False)
    assert opt.sampled_policy is lin
    assert abs(entry.kl - entry.kl_target) < 0.1 * entry.kl_target
    assert kl_divergence(opt.policy, lin, opt.dynamics) == pytest.approx(entry.kl)


class _ConcaveInU(AssemblyCost):
    """The assembly cost with a hugely negative action Hessian: no eta makes Q_uu positive definite."""

    def expand(self, X, U):
        q = super().expand(X, U)
        q.C[:, 27:, 27:] -= 1e30 * np.eye(3)
        return q


def test_failed_update_keeps_controller_and_shrinks_trust_region(cartesian_samples, caplog):
    env, policy, s = cartesian_samples
    opt = TrajectoryOptimizer(env, _ConcaveInU(STATE_POINT_ERRORS, ACTION_WEIGHT), policy=policy, seed=0)
    with caplog.at_level("WARNING", logger="gddpg.gps.trajopt"):
        entry = opt.update(s)
    assert entry.error is not None and "very large eta" in entry.error and "FAILED" in str(entry)
    assert opt.policy is policy and not entry.converged
    assert opt.trust_region.step_mult == opt.trust_region.min_mult
    assert "keeping the sampled controller" in caplog.text


def test_l2_term_adds_gps_quadratic_to_cost_and_its_expansion(cartesian_samples):
    _, _, s = cartesian_samples
    X, U = s.X[:1], s.U[:1]
    paper, shaped = PAPER, AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT, l2=1000.0)
    e = X[0, :, 12:21].reshape(-1, 3, 3)
    # known answer: 1/2 l2 sum_p |e_p|^2 on top of the paper's smoothed cost, the action part unchanged
    np.testing.assert_allclose(
        shaped.evaluate(X, U) - paper.evaluate(X, U), 500.0 * (e * e).sum(axis=(1, 2))[None], rtol=1e-10
    )
    qp, qs = paper.expand(X, U), shaped.expand(X, U)
    np.testing.assert_allclose(
        qs.C[:, 12:21, 12:21] - qp.C[:, 12:21, 12:21], np.broadcast_to(1000.0 * np.eye(9), (20, 9, 9)), atol=1e-9
    )
    np.testing.assert_allclose(qs.C_final[12:21, 12:21] - qp.C_final[12:21, 12:21], 1000.0 * np.eye(9), atol=1e-9)
    np.testing.assert_allclose(qs.evaluate(X, U), shaped.evaluate(X, U), rtol=1e-10)  # exact at the expansion point
    np.testing.assert_array_equal(qs.action_const, qp.action_const)
    with pytest.raises(ValueError, match="l2 must be"):
        AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT, l2=-1.0)


def test_action_std_is_a_fraction_of_the_limits_at_any_torque_scale():
    from gddpg.sim.supervisor import action_std

    np.testing.assert_allclose(action_std(gddpg.make_env("lego-2x2", horizon=5), 0.01), np.full(6, 0.01))
    np.testing.assert_allclose(
        action_std(gddpg.make_env("lego-2x2", horizon=5, torque_scale=0.01), 0.01), np.full(6, 1.0)
    )  # 1.5 N m on the big joints either way
    np.testing.assert_allclose(
        action_std(gddpg.make_env("lego-2x2", horizon=5, action_mode="cartesian"), 0.1), np.full(3, 0.1)
    )
    env = gddpg.make_env("lego-2x2", horizon=5, torque_scale=0.5)
    opt = TrajectoryOptimizer(env, PAPER, init_std=action_std(env, 0.01), seed=0)
    np.testing.assert_allclose(np.sqrt(np.diagonal(opt.policy.cov[0])), np.full(6, 0.02))
    np.testing.assert_allclose(
        np.sqrt(np.diagonal(TrajectoryOptimizer(env, PAPER, init_std=0.3, seed=0).policy.cov[0])), np.full(6, 0.3)
    )
    with pytest.raises(ValueError, match="init_std must be one std or 6"):
        TrajectoryOptimizer(env, PAPER, init_std=np.full(3, 0.1))
    with pytest.raises(ValueError, match="fraction must be"):
        action_std(env, 0.0)


def test_point_velocity_state_matches_finite_differences_of_the_point_errors():
    import mujoco

    from gddpg.sim.supervisor import state_with_point_velocities

    env = gddpg.make_env("lego-2x2", horizon=5)
    env.reset(seed=0)
    u = env.unwrapped
    u.data.qvel[:] = np.array([0.01, -0.02, 0.015, 0.03, -0.01, 0.02])
    mujoco.mj_forward(u.model, u.data)
    x = state_with_point_velocities(env)
    assert x.shape == (30,)
    np.testing.assert_array_equal(x[:21], u.get_state()[:21])
    h = 1e-6  # move the joints along qvel for h seconds: the points move by h * their velocity
    qpos = u.data.qpos.copy()
    mujoco.mj_integratePos(u.model, u.data.qpos, u.data.qvel, h)
    mujoco.mj_forward(u.model, u.data)
    fd = (u.get_state()[12:21] - x[12:21]) / h
    u.data.qpos[:] = qpos
    np.testing.assert_allclose(x[21:30], fd, rtol=1e-3, atol=1e-9)
    assert np.abs(x[21:30]).max() > 1e-3


def test_an_update_whose_samples_cost_five_times_as_much_is_rejected_and_redone_smaller():
    import dataclasses

    env = gddpg.make_env("lego-2x2", action_mode="cartesian", horizon=10)
    opt = TrajectoryOptimizer(env, PAPER, init_var=0.04, n_samples=3, seed=0)
    first = opt.iterate()
    good_policy, prior_size, mult = opt.policy, opt.prior.X.shape[0], opt.trust_region.step_mult
    s = opt.evaluate(3)
    bad = dataclasses.replace(
        s, R=s.R * (6.0 * first.sample_cost / -s.returns.mean())
    )  # 6 x the previous samples' cost
    entry = opt.update(bad)
    assert (
        entry.error is not None
        and entry.error.startswith("step rejected: sample cost")
        and entry.sample_cost == pytest.approx(6.0 * first.sample_cost)
    )
    assert opt.trust_region.step_mult == pytest.approx(0.1 * mult) and entry.kl_target == pytest.approx(
        0.2 * 0.1 * mult * 10
    )
    assert opt.prior.X.shape[0] == prior_size and len(opt.history) == 2  # the rejected samples are logged, not fitted
    assert (
        opt.policy is not good_policy and abs(entry.kl - entry.kl_target) < 0.1 * entry.kl_target
    )  # a smaller step from the same samples
    ok = opt.update(dataclasses.replace(s, R=s.R * (4.0 * first.sample_cost / -s.returns.mean())))  # 4 x: accepted
    assert ok.error is None and opt.prior.X.shape[0] > prior_size
    with pytest.raises(ValueError, match="reject_factor must be"):
        TrajectoryOptimizer(env, PAPER, reject_factor=0.5)


def test_sample_data_action_bound_clips_and_records_what_ran():
    """action_bound b: every executed action lies in the middle b of the box, and U holds the clipped action, not the
    controller's.
    """
    env = gddpg.make_env("lego-2x2", action_mode="cartesian", horizon=10)
    wide = LinearGaussianPolicy.constant(10, 27, 3, 1.0)  # std 1: most draws beyond ±0.2
    bound = np.array([0.2, 0.5, 1.0])
    S = sample_data(env, wide, 3, np.random.default_rng(0), action_bound=bound)
    assert np.all(np.abs(S.U) <= bound + 1e-12)
    assert np.allclose(
        np.abs(S.U).max(axis=(0, 1)), bound
    )  # the bound is reached: the draws were clipped, not rescaled
    same = sample_data(env, wide, 3, np.random.default_rng(0), action_bound=1.0)
    full = sample_data(env, wide, 3, np.random.default_rng(0))
    assert np.array_equal(same.U, full.U) and np.array_equal(same.X, full.X)  # b = 1 is the env's own box
    with pytest.raises(ValueError, match=r"action_bound must lie in \(0, 1\]"):
        sample_data(env, wide, 1, np.random.default_rng(0), action_bound=0.0)
