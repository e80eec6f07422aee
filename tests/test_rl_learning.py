"""Each algorithm clearly beats a random policy on a short seeded Pendulum-v1 run (6k env steps)."""

import numpy as np
import pytest

from gddpg.algorithms import get_algorithm, make_trainer
from gddpg.presets import get_preset
from gddpg.rl import TrainConfig, evaluate_policy

# Small, fast Pendulum setting: the pendulum preset (RL Zoo's tuning) with 64x64 networks.
SMALL = dict(hidden_sizes=(64, 64))


class _RandomAgent:
    def __init__(self, dim, seed):
        self.dim, self.rng = dim, np.random.default_rng(seed)

    def act(self, obs, deterministic=True):
        return self.rng.uniform(-1, 1, self.dim)


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_improves_clearly_over_random_policy_on_pendulum(algo):
    cfg = get_algorithm(algo).config_cls().replace(**{**get_preset("pendulum").config_overrides(algo), **SMALL})
    tr = make_trainer(
        algo, "Pendulum-v1", cfg, TrainConfig(rollouts=30, seed=0, eval_every=0, eval_episodes=5, progress=False)
    )
    rows = tr.train()
    random_return, _ = evaluate_policy(_RandomAgent(1, 0), tr.eval_env, tr.scaling, 5, seed=0)
    assert random_return < -1000  # the known range of a random Pendulum policy (about -1200 to -1500)
    trained = rows[-1]["eval_return"]
    assert trained > random_return + 500, (trained, random_return)
    assert trained > -700, trained
    assert rows[-1]["env_steps"] == 6000 and rows[-1]["updates"] == 5001
