"""Training for robustness (issue: adaptability): a clearance drawn per episode, a noisy hole
estimate, a force penalty.
"""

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
            np.testing.assert_allclose(
                getattr(env.model, field)[g], getattr(fresh.model, field)[f], atol=1e-12, err_msg=field
            )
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


def test_clearance_choices_draw_each_choice_equally_and_build_its_fixture():
    choices = (0.0, 1e-6, 1e-5, 1e-4)
    env = make_env("lego-2x2", clearance_choices=choices)
    drawn = []
    for seed in range(400):
        env.reset(seed=seed)
        drawn.append(env.clearance)
    counts = [drawn.count(c) for c in choices]
    assert sum(counts) == 400 and all(70 <= n <= 130 for n in counts)  # 100 each; 3 sigma of a binomial(400, 1/4) is 26
    fresh = make_env("lego-2x2", clearance=drawn[-1]).unwrapped
    np.testing.assert_allclose(
        env.model.geom_size[env._fixture_geoms], fresh.model.geom_size[fresh._fixture_geoms], atol=1e-12
    )


def _push(env, steps=40):
    """A fixed joint-torque push into the fixture: the arm drives the brick down onto the rim."""
    env.reset(seed=0)
    action = np.zeros(6)
    action[1], action[2] = 0.3, -0.3
    return [env.step(action) for _ in range(steps)]


def test_the_force_penalty_charges_each_newton_over_the_limit_and_nothing_else():
    plain, charged = _push(make_env("lego-2x2")), _push(make_env("lego-2x2", force_penalty=1e-4))
    excess = np.array([info["force_excess"] for *_, info in charged])
    assert excess.max() > 100.0  # the push crosses the 150 N limit by a lot
    assert np.all(excess >= 0.0) and np.any(excess == 0.0)  # free in the steps below the limit
    for (_, r_plain, *_), (_, r, *_, info) in zip(plain, charged, strict=True):
        assert r == pytest.approx(
            r_plain - 1e-4 * info["force_excess"], abs=1e-12
        )  # the same physics, the charge on top
    assert max(info["peak_force"] for *_, info in charged) == pytest.approx(
        150.0 + excess.max()
    )  # the excess is over 150 N


@pytest.mark.parametrize(
    "options",
    [
        {"clearance_range": (2e-4, 1e-4)},
        {"clearance_range": (0.0, 0.01)},
        {"clearance_range": 1e-4},
        {"hole_estimate_noise": -1.0},
        {"clearance_choices": (1e-4,)},
        {"clearance_choices": (0.0, 0.01)},
        {"clearance_choices": (0.0, 1e-4), "clearance_range": (0.0, 1e-4)},
        {"force_penalty": -1.0},
        {"force_penalty": 1e-4, "force_limit": None},
    ],
)
def test_bad_robustness_options_name_themselves(options):
    with pytest.raises(ValueError, match=next(iter(options))):
        make_env("lego-2x2", **options)
