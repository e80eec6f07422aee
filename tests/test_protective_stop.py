"""The protective stop: the limits end an episode, name themselves, and a stop never pays.

Known answers: a press harder than the force limit crosses it and nothing
else does; full joint torques cross the speed limit within one control step;
a stopped episode's return is at most that of holding still at its start.
"""

import mujoco
import numpy as np
import pytest

from gddpg import make_env
from gddpg.benchmarks import contact
from gddpg.rl.episodes import episode_stats
from gddpg.sim.control import site_jacobian
from gddpg.sim.options import HONEST_IMPACT_SPEED


def _press_until_done(env, force: float, steps: int = 15):
    ref = env.data.site_xpos[env.part_site].copy()
    free = np.array([False, False, True])
    for k in range(steps):
        ctrl = contact._wrench_ctrl(env, np.array([0.0, 0.0, -force * min(1.0, (k + 1) / 5)]), free, ref)
        _, reward, terminated, truncated, info = env.step(ctrl)
        if terminated or truncated:
            return k + 1, terminated, info
    return steps, False, info


def _on_the_rim(**options):
    env = make_env("lego-2x2", start_radius=0.0, start_height=0.0, **options)
    contact._place(env, env.true_hole + [3e-3, 0.0, 1e-5])
    return env


def test_pressing_past_the_force_limit_stops_the_episode_and_names_the_limit():
    env = _on_the_rim(force_limit=60.0, protective_stop=True)
    steps, terminated, info = _press_until_done(env, force=100.0)
    assert terminated and steps < 15
    stop = info["protective_stop"]
    assert stop["limit"] == "force_limit" and stop["bound"] == 60.0 and 60.0 < stop["value"] < 100.0
    assert info["peak_force"] == pytest.approx(stop["value"], rel=0.2)


def test_a_press_below_the_force_limit_runs_on():
    env = _on_the_rim(force_limit=60.0, protective_stop=True)
    steps, terminated, info = _press_until_done(env, force=40.0)
    assert not terminated and steps == 15 and info["protective_stop"] is None
    assert 35.0 < info["peak_force"] < 60.0


def test_full_torque_crosses_the_speed_limit_within_a_control_step():
    env = make_env("lego-2x2", protective_stop=True)
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.ones(6))
    assert terminated and info["protective_stop"]["limit"] == "speed_limit"
    assert info["protective_stop"]["value"] > env.speed_limit and info["protective_stop"]["step"] == 1


def test_without_the_stop_the_limits_are_only_monitored_and_logged():
    env = make_env("lego-2x2")  # protective_stop=False by default
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(np.ones(6))
    assert not terminated and not truncated
    stats = episode_stats(info)
    assert stats["protective_stop"] == "speed_limit" and stats["peak_speed"] > env.speed_limit
    unmonitored = make_env("lego-2x2", speed_limit=None, force_limit=None)
    unmonitored.reset(seed=0)
    assert unmonitored.step(np.ones(6))[4]["protective_stop"] is None


def _episode_return(env, policy, seed: int = 0) -> float:
    env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        _, r, terminated, truncated, _ = env.step(policy())
        total, done = total + r, terminated or truncated
    return total


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_stop_never_pays(seed):
    env = make_env("lego-2x2", protective_stop=True)
    down = np.array([0.0, 1.0, -1.0, 0.0, 0.0, 0.0])  # slam the brick down onto the fixture
    crash = _episode_return(env, lambda: down, seed)
    hover = _episode_return(env, lambda: np.zeros(6), seed)  # zero torque: gravity-compensated, it holds still
    assert crash < hover
    # holding still crosses no limit: the same return as with the stop off
    no_stop = make_env("lego-2x2")
    assert _episode_return(no_stop, lambda: np.zeros(6), seed) == pytest.approx(hover)


def _falling(env, speed: float, reset: bool = True):
    """The part above the rim (3 mm off the opening), falling at ``speed`` (m/s): 6 ms from it, so that the first
    low-level sample (4 ms) sees it still free and the second sees it arrive."""
    pos = env.true_hole + [3e-3, 0.0, 0.006 * speed]
    if reset:
        contact._place(env, pos, np.array([0.0, 0.0, -speed]))
        return
    d = env.data
    d.qpos[:] = env._solve_ik(d.qpos.copy(), pos)
    mujoco.mj_forward(env.model, d)
    d.qvel[:] = np.linalg.solve(site_jacobian(env.model, d, env.part_site), [0.0, 0.0, -speed, 0.0, 0.0, 0.0])
    mujoco.mj_forward(env.model, d)


@pytest.mark.parametrize("speed", [0.01, 0.1, 0.3])
def test_impact_speed_is_the_speed_the_part_arrives_at(speed):
    # the arm holds no torque (gravity compensated): the part coasts onto the rim, its joints' damping (48 N m s/rad
    # at the shoulder and elbow) taking a few % of its speed per ms: it arrives at 0.75-1.1 of ``speed`` (the coupled
    # joints add a little lateral speed)
    env = make_env("lego-2x2", start_radius=0.0, start_height=0.0)
    env.reset(seed=0)
    assert env.step(np.zeros(6))[4]["impact_speed"] is None  # hovering above the hole touches nothing
    _falling(env, speed)
    info = env.step(np.zeros(6))[4]
    assert 0.75 * speed < info["impact_speed"] < 1.1 * speed
    assert episode_stats(info)["impact_speed"] == info["impact_speed"]


def test_impact_speed_keeps_the_fastest_arrival_and_resets_with_the_episode():
    env = make_env("lego-2x2", start_radius=0.0, start_height=0.0)
    _falling(env, 0.1)
    first = env.step(np.zeros(6))[4]["impact_speed"]
    assert 0.075 < first < 0.11
    _falling(env, 0.01, reset=False)  # lifted off and put down slowly: still the faster arrival
    assert env.step(np.zeros(6))[4]["impact_speed"] == first
    _falling(env, 0.3, reset=False)  # a faster arrival
    assert 0.225 < env.step(np.zeros(6))[4]["impact_speed"] < 0.33
    _, info = env.reset(seed=1)
    assert info["impact_speed"] is None


def test_the_slow_zone_caps_the_arrival_and_still_seats():
    # straight down at 50 mm/s from 10 mm above the hole: without a zone the part arrives at the command's speed;
    # with a 4 mm zone the controller slows it to the honest 15 mm/s before it arrives, and it still seats
    arrivals = {}
    for zone in (None, 0.004):
        env = make_env(
            "lego-2x2", action_mode="cartesian", max_velocity=0.05, start_radius=0.0, start_height=0.01, slow_zone=zone
        )
        env.reset(seed=0)
        for _ in range(60):
            info = env.step(np.array([0.0, 0.0, -1.0]))[4]
        assert info["success"]
        arrivals[zone] = info["impact_speed"]
    assert arrivals[None] == pytest.approx(0.05, rel=0.05)
    assert arrivals[0.004] <= HONEST_IMPACT_SPEED * 1.01


def test_the_slow_zone_is_cartesian_only_and_checked():
    with pytest.raises(ValueError, match="slow_zone caps the cartesian controller"):
        make_env("lego-2x2", slow_zone=0.004)
    with pytest.raises(ValueError, match=r"slow_zone .*\[0, 0.05\]"):
        make_env("lego-2x2", action_mode="cartesian", slow_zone=0.1)
