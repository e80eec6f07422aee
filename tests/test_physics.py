"""The simulated physics holds: the acceptance checks of the assembly tasks.

Each test compares against a physical answer: a controller that knows the
true hole seats the part; a misaligned one cannot (no tunnelling); contact
penetration stays a small fraction of the clearance; the wrist sensor reads
the weight of what it carries and the rim's push.
"""

import mujoco
import numpy as np
import pytest

from gddpg import make_env
from gddpg.benchmarks import contact
from gddpg.sim.env import FORCE_LIMIT, SPEED_LIMIT
from gddpg.sim.scripted import ScriptedInsertion, run_episode
from gddpg.sim.tasks import TASKS

# The scripted controller inserts at 2 mm/s (slow on purpose, so it also works
# at zero clearance) and needs about 6 s; run it with a 10 s horizon.
HORIZON = 250
# Seating alone needs less. Measured at clearance 0, 1e-6 and 1e-4 with seeds 0-19: the brick is seated by step
# 137 (torque mode, clearance >= 1e-6), 171 (torque, zero clearance) or 125 (cartesian), and penetration peaks by
# step 169, except at zero clearance in torque mode, where it creeps on while the brick is held down (5.72 um at
# step 200, 5.77 um at 250, against the 50 um bound). 200 steps (8 s) keep the seating and over a second of holding.
SEAT_HORIZON = 200
MODES = ("torque", "cartesian")


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("clearance", [1e-4, 1e-5, 1e-6, 0.0])
def test_scripted_insertion_seats_the_brick(mode, clearance):
    env = make_env("lego-2x2", clearance=clearance, action_mode=mode, horizon=SEAT_HORIZON, substep_diagnostics=True)
    policy = ScriptedInsertion(env)
    results = [run_episode(env, policy, seed=seed) for seed in range(20)]
    seated = sum(r.success for r in results)
    assert seated >= 19, f"seated {seated}/20"
    deepest = max(r.max_penetration for r in results)
    # Checks 1 and 3: penetration below 25% of 0.1 mm, below 0.05 mm at every clearance.
    assert deepest < 0.05e-3
    if clearance == 1e-4:
        assert deepest < 0.25 * clearance
    assert all(r.warnings == 0 for r in results)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("error", [(1e-3, 0.0), (0.0, -1e-3), (7e-4, 7e-4)])
def test_misaligned_brick_rests_on_the_rim(mode, error):
    env = make_env("lego-2x2", action_mode=mode, horizon=HORIZON, substep_diagnostics=True)
    result = run_episode(env, ScriptedInsertion(env, lateral_error=error), seed=3)
    assert not result.success
    # It sits on the rim (leading face within 0.1 mm of the opening, slightly
    # tilted by the push), never deeper than the 20 um edge break plus contact
    # compliance: not through the wall or the floor.
    assert -0.1e-3 < result.insertion_depth < 0.05e-3
    assert result.max_depth < 0.05e-3
    assert result.max_penetration < 0.05e-3
    assert result.peak_force > 1.0  # it really pushed on the rim


def test_random_torques_at_the_limits_stay_stable():
    env = make_env("lego-2x2", action_mode="torque", horizon=150)
    rng = np.random.default_rng(0)
    for episode in range(200):
        obs, info = env.reset(seed=episode)
        for _ in range(env.horizon):
            obs, reward, terminated, truncated, info = env.step(rng.choice([-1.0, 1.0], size=6))
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            assert np.all(np.isfinite(env.wrist_wrench()))
            if terminated or truncated:
                break
        assert info["warnings"] == 0, f"episode {episode}: MuJoCo warnings {env.data.warning.number}"


def _tool_mass(env) -> float:
    tool = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, "tool")
    return float(env.model.body_subtreemass[tool])


def _sensor_force_world(env) -> np.ndarray:
    return env.data.site_xmat[env.ft_site].reshape(3, 3) @ env.wrist_wrench()[:3]


def test_wrist_sensor_reads_the_carried_weight_at_rest():
    env = make_env("lego-2x2")
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(6))
    weight = _tool_mass(env) * -env.model.opt.gravity[2]
    # The sensor measures the flange's push on the tool: up, equal to the weight.
    force = _sensor_force_world(env)
    assert force[2] == pytest.approx(weight, rel=0.05)
    assert np.linalg.norm(force[:2]) < 0.05 * weight


def test_wrist_sensor_reads_the_rim_pushing_back():
    env = make_env("lego-2x2", horizon=120)
    policy = ScriptedInsertion(env, lateral_error=(1e-3, 0.0))
    obs, _ = env.reset(seed=0)
    policy.reset()
    for _ in range(120):
        obs, *_ = env.step(policy(obs))
    contact = env.contact_force()
    assert contact[2] > 1.0  # the rim pushes the brick up
    weight = _tool_mass(env) * -env.model.opt.gravity[2]
    force = _sensor_force_world(env)
    # Quasi-static: flange push + contact force + gravity = 0 on the tool and brick.
    assert force[2] < 0.0  # the flange now pushes down, against the rim
    assert force[2] == pytest.approx(weight - contact[2], abs=0.05 * contact[2])


@pytest.mark.parametrize("mode", MODES)
def test_ujoint_needs_both_alignments(mode):
    env = make_env("ujoint", action_mode=mode, horizon=HORIZON)
    stages = env.geometry.stages
    aligned = run_episode(env, ScriptedInsertion(env), seed=0)
    assert aligned.success
    first = run_episode(env, ScriptedInsertion(env, lateral_error=(1e-3, 0.0)), seed=0)
    assert not first.success and first.max_depth < stages[0] + 0.1e-3  # stopped at the first match
    second = run_episode(env, ScriptedInsertion(env, lateral_error=(0.0, 1e-3)), seed=0)
    assert not second.success
    assert stages[1] - 0.2e-3 < second.max_depth < stages[1] + 0.1e-3  # passed the first, stopped at the second


@pytest.mark.parametrize("task", ["lego-4x2", "lego-4x2-incomplete", "lego-cylinder"])
def test_adaptability_shapes_are_insertable(task):
    env = make_env(task, horizon=HORIZON, substep_diagnostics=True)
    result = run_episode(env, ScriptedInsertion(env), seed=1)
    assert result.success and result.max_penetration < 0.05e-3


# ----- contact at the protective-stop limits (gddpg bench contact prints the same rows) -----
def _bound(clearance: float) -> float:
    """Penetration allowed: 25 % of the clearance, and 10 um absolute at 10 um and below."""
    return max(0.25 * clearance, 1e-5) if clearance > 1e-5 else 1e-5


@pytest.mark.parametrize("offset", [1e-3, 3e-3])
def test_pressing_the_rim_at_the_force_limit_stays_honest(offset):
    r = contact.press(FORCE_LIMIT, offset)
    assert r.peak_force > 0.95 * FORCE_LIMIT  # it really pressed that hard
    assert r.max_penetration < _bound(1e-4)
    # on the rim, not through it: its face centre (over the opening) tips down by the 20 um edge break,
    # the contact's give and the wrist's compliance, 0.09 mm measured at 1 mm off
    assert -0.05e-3 < r.final_depth < 0.2e-3 and not r.below_rim_outside


@pytest.mark.parametrize("clearance", [0.0, 1e-6, 1e-4])
def test_pushing_sideways_in_the_hole_at_the_force_limit_stays_honest(clearance):
    r = contact.push(FORCE_LIMIT, clearance)
    assert r.peak_force > 0.95 * FORCE_LIMIT
    assert r.max_penetration < _bound(clearance)
    assert not r.below_rim_outside


@pytest.mark.parametrize("offset", [1e-3, 3e-3, 0.0])  # 0: onto the floor of the hole
def test_impacts_at_the_speed_limit_stay_honest(offset):
    r = contact.impact(SPEED_LIMIT, offset)
    assert r.max_penetration < _bound(1e-4)
    assert not r.below_rim_outside
    if offset:
        assert -0.05e-3 < r.final_depth < 0.1e-3  # stopped on the rim
    else:
        assert r.final_depth > 0.006 - 0.05e-3  # on the floor, at full depth


def test_the_table_is_as_rigid_as_the_fixture():
    pressed, hit = contact.table(force=FORCE_LIMIT), contact.table(speed=SPEED_LIMIT)
    assert pressed.peak_force > 0.95 * FORCE_LIMIT
    assert pressed.max_penetration < _bound(1e-4) and hit.max_penetration < _bound(1e-4)
    # the same law as the rim: within a few micrometres of pressing the fixture with the same force
    assert abs(pressed.max_penetration - contact.press(FORCE_LIMIT, 3e-3).max_penetration) < 5e-6


def test_an_impact_beyond_the_speed_limit_is_what_the_stop_prevents():
    # the measured reason for the limit: an impact overshoots by about speed x timestep
    r = contact.impact(0.3, 3e-3)
    assert r.max_penetration > 0.5 * 0.3 * 1e-3


@pytest.mark.parametrize("task", TASKS)
def test_random_full_torque_episodes_stop_before_any_dishonest_contact(task):
    before, _, stops = contact.random_episodes(task, episodes=10, seed=1)
    assert stops == 10  # uniform random full torques cross the speed limit in every episode
    assert before < _bound(1e-4)
