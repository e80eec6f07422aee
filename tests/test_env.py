"""The Gymnasium interface of the assembly tasks: API, layouts, seeding, errors."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gddpg
from gddpg import TASKS, make_env
from gddpg.gps.cost import SMOOTHING, smooth_cost
from gddpg.sim.cost import ACTION_WEIGHT, assembly_cost
from gddpg.sim.env import OBS_SCALE


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("mode", ["torque", "cartesian"])
def test_envs_pass_gymnasium_checker(task, mode):
    env = make_env(task, action_mode=mode, horizon=5)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == ((6,) if mode == "torque" else (3,))


def test_registered_ids():
    lego = gym.make("gddpg/LegoInsertion-v0")
    ujoint = gym.make("gddpg/UJoint-v0")
    assert lego.unwrapped.task == "lego-2x2" and ujoint.unwrapped.task == "ujoint"
    assert isinstance(make_env("Pendulum-v1").unwrapped, gym.Env)


def test_same_seed_and_actions_give_identical_episodes():
    def rollout():
        env = make_env("lego-2x2", hole_offset=0.002, horizon=20)
        obs, _ = env.reset(seed=7)
        rng = np.random.default_rng(1)
        out = [obs]
        for _ in range(20):
            obs, *_ = env.step(rng.uniform(-0.2, 0.2, 6))
            out.append(obs)
        return np.array(out), env.true_hole.copy()

    a, hole_a = rollout()
    b, hole_b = rollout()
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(hole_a, hole_b)


def test_different_seeds_move_the_start_and_the_hole():
    env = make_env("lego-2x2", hole_offset=0.002)
    env.reset(seed=0)
    start0, hole0 = env.data.site_xpos[env.part_site].copy(), env.true_hole.copy()
    env.reset(seed=1)
    assert not np.allclose(start0, env.data.site_xpos[env.part_site])
    assert not np.allclose(hole0, env.true_hole)
    assert np.linalg.norm(env.true_hole[:2] - env.nominal_hole[:2]) <= 0.002


def test_a_seed_gives_the_same_start_at_every_hole_offset_and_the_offset_scales_with_its_radius():
    starts, offsets = [], []
    for radius in (0.0, 0.001, 0.003):
        env = make_env("lego-2x2", hole_offset=radius)
        _, info = env.reset(seed=5)
        starts.append(env.data.site_xpos[env.part_site].copy())
        offsets.append(info["hole_offset"])
    np.testing.assert_array_equal(starts[0], starts[1])
    np.testing.assert_array_equal(starts[0], starts[2])
    assert np.all(offsets[0] == 0.0) and np.linalg.norm(offsets[1]) > 0
    np.testing.assert_allclose(
        offsets[2], 3 * offsets[1], rtol=1e-9
    )  # same direction, radius x 3 (uniform-in-disc draw)


def test_start_region_and_observation_layout():
    env = make_env("lego-2x2", start_radius=0.003, start_height=0.004)
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        raw = obs * OBS_SCALE
        lateral = np.linalg.norm(raw[:2])
        assert lateral <= 0.003 + 1e-9  # [0:3] part position in the nominal hole frame
        assert raw[2] == pytest.approx(0.004, abs=1e-9)
        assert np.linalg.norm(raw[3:6]) < 1e-8  # starts with the seated orientation
        np.testing.assert_allclose(raw[18:24], env.data.qpos)  # joint positions
        assert not info["success"]


def test_observation_uses_nominal_hole_and_state_uses_true_hole():
    env = make_env("lego-2x2", hole_offset=0.004)
    obs, info = env.reset(seed=3)
    offset = info["hole_offset"]
    assert np.linalg.norm(offset) > 0
    raw = obs * OBS_SCALE
    np.testing.assert_allclose(raw[:3], env.data.site_xpos[env.part_site] - env.nominal_hole, atol=1e-12)
    state = env.get_state()
    assert state.shape == (env.state_dim,) == (27,)
    # state [12:15]: the leading-face centre point minus its target in the *true* hole
    expected = env.data.site_xpos[env.part_site] - (env.true_hole - [0, 0, env.geometry.depth])
    np.testing.assert_allclose(state[12:15], expected, atol=1e-12)


def test_reward_is_minus_the_paper_cost():
    env = make_env("lego-2x2")
    env.reset(seed=0)
    action = np.full(6, 0.1)
    _, reward, *_ = env.step(action)
    errors = env.get_state()[12:21].reshape(3, 3)
    expected = 1e-4 * np.linalg.norm(action) + sum(np.linalg.norm(e) for e in errors)
    assert reward == pytest.approx(-expected, rel=1e-12)
    assert assembly_cost(errors, action) == pytest.approx(expected, rel=1e-12)


def test_smooth_cost_derivatives_match_finite_differences():
    rng = np.random.default_rng(0)
    d, u = rng.normal(scale=1e-3, size=(3, 3)), rng.normal(size=6)
    l0, l_d, l_dd, l_u, l_uu = smooth_cost(d, u, ACTION_WEIGHT)
    # sqrt(|d|^2 + alpha) exceeds |d| by at most sqrt(alpha), for each of the 3 points and the action
    assert 0.0 < l0 - assembly_cost(d, u) <= (3 + 1e-4) * np.sqrt(SMOOTHING)
    eps = 1e-8  # central differences: the curvature is ~1/|d| ~ 1e3

    def at_point(i, h):
        dp = d.copy().ravel()
        dp[i] += h
        return smooth_cost(dp.reshape(3, 3), u, ACTION_WEIGHT)

    def at_action(i, h):
        up = u.copy()
        up[i] += h
        return smooth_cost(d, up, ACTION_WEIGHT)

    for i in range(9):
        (lp, gp, *_), (lm, gm, *_) = at_point(i, eps), at_point(i, -eps)
        assert (lp - lm) / (2 * eps) == pytest.approx(l_d[i], rel=1e-5, abs=1e-8)
        np.testing.assert_allclose((gp - gm) / (2 * eps), l_dd[i], rtol=1e-4, atol=1e-3)
    for i in range(6):
        (lp, _, _, gp, _), (lm, _, _, gm, _) = at_action(i, 1e-5), at_action(i, -1e-5)
        assert (lp - lm) / 2e-5 == pytest.approx(l_u[i], rel=1e-5, abs=1e-12)
        np.testing.assert_allclose((gp - gm) / 2e-5, l_uu[i], rtol=1e-4, atol=1e-10)


def test_truncation_at_horizon_and_termination_on_success():
    env = make_env("lego-2x2", horizon=3)
    env.reset(seed=0)
    flags = [env.step(np.zeros(6))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]

    from gddpg.sim.scripted import ScriptedInsertion

    env = make_env("lego-2x2", horizon=250, terminate_on_success=True)
    policy = ScriptedInsertion(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps += 1
    assert terminated and not truncated and info["success"] and steps < 250


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"task": "lego-3x3"}, "task"),
        ({"clearance": -1e-4}, "clearance"),
        ({"hole_offset": 0.02}, "hole_offset"),
        ({"action_mode": "velocity"}, "action_mode"),
        ({"horizon": 0}, "horizon"),
        ({"control_dt": 0.0425}, "control_dt"),
        ({"start_radius": -1.0}, "start_radius"),
        ({"torque_scale": 0.0}, "torque_scale"),
    ],
)
def test_bad_options_name_themselves(options, name):
    with pytest.raises(ValueError, match=name):
        make_env(**options)


def test_bad_action_shape():
    env = make_env("lego-2x2")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))


def test_package_exports():
    assert set(gddpg.TASKS) == {"lego-2x2", "lego-4x2", "lego-4x2-incomplete", "lego-cylinder", "ujoint"}


def test_torque_scale_scales_the_motor_torque():
    full, scaled = make_env("lego-2x2"), make_env("lego-2x2", torque_scale=0.1)
    for env in (full, scaled):
        env.reset(seed=0)
        env.step(np.full(6, 0.5))
    # joint torque of a motor = its scalar force (the normalized command) times its gear
    torque = {id(env): env.data.actuator_force * env.model.actuator_gear[:, 0] for env in (full, scaled)}
    np.testing.assert_allclose(torque[id(full)], 0.5 * np.array([150, 150, 150, 28, 28, 28]), rtol=1e-12)
    np.testing.assert_allclose(torque[id(scaled)], 0.1 * torque[id(full)], rtol=1e-12)


def test_an_unknown_option_is_named_by_make_env_itself():
    with pytest.raises(
        ValueError, match="env option foo is not an option of task 'lego-2x2'; its options are clearance, "
    ):
        make_env("lego-2x2", foo=1)


def test_env_options_are_the_envs_settings_with_their_defaults():
    import dataclasses
    import inspect

    from gddpg.sim.env import AssemblyEnv, env_option_names
    from gddpg.sim.options import EnvOptions, option_names

    env = AssemblyEnv()
    assert env.options == EnvOptions()
    for f in dataclasses.fields(EnvOptions):  # every option, with its one default, is what the env runs with
        if f.name not in ("contact", "gravity_compensation"):
            assert getattr(env, f.name) == f.default, f.name
    assert env.n_substeps == 40 and env.lowlevel_substeps == 4  # 0.04 s / 1 ms, 4 ms / 1 ms
    assert list(inspect.signature(AssemblyEnv).parameters) == option_names() == ["task", *env_option_names("lego-2x2")]
    assert option_names()[:3] == ["task", "clearance", "hole_offset"] and len(option_names()) == 24
    positional = AssemblyEnv("ujoint", 5e-5, horizon=7)  # by position in EnvOptions' order, as the env always took them
    assert (positional.task, positional.clearance, positional.horizon) == ("ujoint", 5e-5, 7)
    assert make_env("lego-2x2", horizon=12, action_mode="cartesian").unwrapped.options == EnvOptions(
        horizon=12, action_mode="cartesian"
    )


def test_env_options_are_checked_and_stored_as_checked():
    import dataclasses

    from gddpg.sim.options import EnvOptions, flag_options

    o = EnvOptions(clearance_range=[0, 1e-4], horizon=np.int64(20), start_radius=0)
    assert o.clearance_range == (0.0, 1e-4) and o.clearance == 0.0  # built at the tightest clearance
    assert type(o.horizon) is int and type(o.start_radius) is float
    assert EnvOptions(clearance_choices=[2e-4, 5e-5]).clearance == 5e-5
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.horizon = 5
    assert flag_options() == {"gravity_compensation", "terminate_on_success", "substep_diagnostics", "protective_stop"}


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"torque_scale": 2.0}, "torque_scale must be a number in [0.0001, 1]; got 2.0"),
        ({"hole_offset": 0.02}, "hole_offset must be a number in [0, 0.00795] m (the hole's half-width); got 0.02"),
        ({"horizon": 0}, "horizon must be an integer >= 1; got 0"),
        ({"control_dt": 0.0425}, "control_dt must be a multiple of timestep (0.001 s); got 0.0425"),
        ({"lowlevel_dt": 0.003}, "lowlevel_dt must divide control_dt (0.04 s); got 0.003"),
        ({"force_limit": 0.5}, "force_limit must be a number in [1, 10000] N (None: not monitored); got 0.5"),
        ({"force_limit": None, "force_penalty": 0.1}, "force_penalty charges the force above force_limit"),
        (
            {"clearance_range": (2e-4, 1e-4)},
            "clearance_range must be (low, high) with low <= high; got (0.0002, 0.0001)",
        ),
        ({"protective_stop": "yes"}, "protective_stop must be True or False; got 'yes'"),
        (
            {"foo": 1, "bar": 2},
            "env option bar, foo is not an option of AssemblyEnv; its options are task, clearance, hole_offset, ",
        ),
    ],
)
def test_env_option_errors_name_the_option_and_its_range(options, message):
    from gddpg.sim.env import AssemblyEnv
    from gddpg.sim.options import EnvOptions, env_options

    for make in (
        (env_options, AssemblyEnv, gddpg.sim.env.registered_env) if "foo" in options else (EnvOptions, AssemblyEnv)
    ):
        with pytest.raises(ValueError) as e:
            make(**options)
        assert str(e.value).startswith(message), (make, str(e.value))
