"""The spiral-search baseline: it seats the brick from the nominal hole and finds a moved one by force alone."""

import numpy as np
import pytest

from gddpg import make_env
from gddpg.sim.scripted import ScriptedInsertion
from gddpg.sim.spiral import SpiralParams, SpiralSearch


def _run(env, policy, seed: int) -> tuple[bool, str]:
    obs, _ = env.reset(seed=seed)
    policy.reset()
    for _ in range(env.horizon):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if info["success"]:
            return True, policy.phase
    return False, policy.phase


@pytest.mark.parametrize("mode", ["cartesian", "torque"])
def test_it_seats_the_brick_when_the_hole_is_where_it_was_taught(mode):
    env = make_env("lego-2x2", action_mode=mode, horizon=150)
    assert all(_run(env, SpiralSearch(env), seed)[0] for seed in range(3))


def test_it_finds_a_moved_hole_by_force_alone():
    # the hole moved by up to 1 mm; the policy is told only the nominal hole
    env = make_env("lego-2x2", action_mode="cartesian", horizon=500, hole_offset=1e-3)
    results = [_run(env, SpiralSearch(env), seed) for seed in range(3)]
    assert all(ok for ok, _ in results)
    assert all(phase == "insert" for _, phase in results)  # it had to search, then dropped into the opening


def test_without_search_a_moved_hole_is_missed():
    # the same episodes with a spiral that cannot leave the nominal point (known answer: rests on the rim)
    env = make_env("lego-2x2", action_mode="cartesian", horizon=200, hole_offset=1e-3)
    stuck = SpiralSearch(env, SpiralParams(max_radius=1e-5))
    obs, _ = env.reset(seed=2)
    stuck.reset()
    for _ in range(env.horizon):
        obs, _, _, _, info = env.step(stuck(obs))
    assert not info["success"] and np.linalg.norm(info["hole_offset"]) > 0.5e-3


def test_bad_parameters_name_themselves():
    env = make_env("lego-2x2")
    with pytest.raises(ValueError, match="SpiralParams.pitch"):
        SpiralSearch(env, SpiralParams(pitch=0.0))


def test_info_reports_the_time_of_first_seating():
    env = make_env("lego-2x2", horizon=250)
    policy = ScriptedInsertion(env)
    obs, info = env.reset(seed=0)
    policy.reset()
    first = None
    assert info["time_to_seat"] is None
    for t in range(env.horizon):
        obs, _, _, _, info = env.step(policy(obs))
        if info["success"] and first is None:
            first = (t + 1) * env.control_dt
    assert first is not None and info["time_to_seat"] == pytest.approx(first)


def test_gddpg_evaluate_runs_the_baseline_by_name(capsys):
    from gddpg.cli import main

    assert main(["evaluate", "spiral", "--episodes", "2", "--env", "horizon=100"]) == 0
    out = capsys.readouterr().out
    assert "spiral baseline on lego-2x2" in out and "success_rate 1.000" in out
    seat = float(out.split("mean_time_to_seat_s ")[1].split()[0])
    assert 0.5 < seat < 4.0  # the descent from 4 mm at 5 mm/s, then the force loop
