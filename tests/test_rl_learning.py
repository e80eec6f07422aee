"""Each algorithm clearly beats a random policy on a short seeded Pendulum-v1 run (6k env steps)."""

import numpy as np
import pytest

from gddpg.algorithms import get_algorithm, make_trainer
from gddpg.rl import TrainConfig, evaluate_policy

# Small, fast Pendulum setting (RL Zoo's gamma and learning rate, 64x64 networks).
FAST = dict(hidden_sizes=(64, 64), gamma=0.98, tau=0.005, batch_size=256, actor_lr=1e-3, critic_lr=1e-3, learning_starts=1000)
EXTRA = {"ddpg": dict(noise="gaussian", noise_sigma=0.1), "td3": {}, "sac": dict(alpha_lr=1e-3)}


class _RandomAgent:
    def __init__(self, dim, seed):
        self.dim, self.rng = dim, np.random.default_rng(seed)

    def act(self, obs, deterministic=True):
        return self.rng.uniform(-1, 1, self.dim)


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_improves_clearly_over_random_policy_on_pendulum(algo):
    cfg = get_algorithm(algo).config_cls().replace(**FAST, **EXTRA[algo])
    tr = make_trainer(algo, "Pendulum-v1", cfg, TrainConfig(rollouts=30, seed=0, eval_every=0, eval_episodes=5, progress=False))
    rows = tr.train()
    random_return, _ = evaluate_policy(_RandomAgent(1, 0), tr.eval_env, tr.scaling, 5, seed=0)
    assert random_return < -1000  # the known range of a random Pendulum policy (about -1200 to -1500)
    trained = rows[-1]["eval_return"]
    assert trained > random_return + 500, (trained, random_return)
    assert trained > -700, trained
    assert rows[-1]["env_steps"] == 6000 and rows[-1]["updates"] == 5001
