"""Training for robustness (issue: adaptability): a clearance drawn per episode, a noisy hole estimate."""

import numpy as np
import pytest

from gddpg import make_env
from gddpg.sim.scripted import ScriptedInsertion, run_episode


@pytest.mark.parametrize("task", ["lego-2x2", "lego-cylinder", "ujoint"])
def test_a_drawn_clearance_builds_the_same_fixture_as_that_clearance(task):
    env = make_env(task, clearance_range=(0.0, 2e-4))
    drawn = set()
    for seed in range(4):
        env.reset(seed=seed)
        fresh = make_env(task, clearance=env.clearance).unwrapped
        g, f = env._fixture_geoms, fresh._fixture_geoms
        for field in ("geom_pos", "geom_size", "geom_quat", "geom_rbound", "geom_aabb"):
            np.testing.assert_allclose(getattr(env.model, field)[g], getattr(fresh.model, field)[f], atol=1e-12, err_msg=field)
        assert env.geometry.hole_half_width == pytest.approx(fresh.geometry.hole_half_width)
        drawn.add(round(env.clearance, 9))
    assert len(drawn) == 4 and all(0.0 <= c <= 2e-4 for c in drawn)


def test_the_brick_seats_at_drawn_clearances_and_the_start_does_not_move():
    env = make_env("lego-2x2", clearance_range=(0.0, 1e-4), horizon=250, action_mode="cartesian")
    plain = make_env("lego-2x2", horizon=250, action_mode="cartesian")
    for seed in range(3):
        env.reset(seed=seed)
        plain.reset(seed=seed)
        np.testing.assert_array_equal(env.data.qpos, plain.data.qpos)  # the draw comes after the start's
        assert run_episode(env, ScriptedInsertion(env), seed=seed).success


def test_a_noisy_hole_estimate_moves_the_observed_frame_by_its_error():
    env = make_env("lego-2x2", hole_offset=2e-3, hole_estimate_noise=1e-4)
    errors = []
    for seed in range(200):
        obs, _ = env.reset(seed=seed)
        part = env.data.site_xpos[env.part_site]
        np.testing.assert_allclose(obs[:3] * 0.01, part - env.hole_estimate, atol=1e-12)
        errors.append(env.hole_estimate[:2] - env.true_hole[:2])
    errors = np.array(errors)
    assert abs(errors.mean()) < 2.5e-5 and np.std(errors) == pytest.approx(1e-4, rel=0.15)  # unbiased, the asked std
    default = make_env("lego-2x2", hole_offset=2e-3)
    default.reset(seed=0)
    np.testing.assert_array_equal(default.hole_estimate, default.nominal_hole)


@pytest.mark.parametrize("options", [{"clearance_range": (2e-4, 1e-4)}, {"clearance_range": (0.0, 0.01)}, {"clearance_range": 1e-4}, {"hole_estimate_noise": -1.0}])
def test_bad_robustness_options_name_themselves(options):
    with pytest.raises(ValueError, match=next(iter(options))):
        make_env("lego-2x2", **options)
