"""DDPG, TD3 and SAC train end to end on lego-2x2, both action modes, through the same loop (tiny budgets)."""

import csv
import math

import pytest

from gddpg.algorithms import get_algorithm, make_trainer
from gddpg.rl import TrainConfig

TINY = dict(hidden_sizes=(32, 32), batch_size=16, learning_starts=15)


@pytest.mark.parametrize("action_mode,act_dim", [("torque", 6), ("cartesian", 3)])
@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_trains_end_to_end_on_lego(algo, action_mode, act_dim, tmp_path):
    cfg = get_algorithm(algo).config_cls().replace(**TINY)
    tc = TrainConfig(rollouts=3, seed=1, eval_every=2, eval_episodes=1, checkpoint_every=0, progress=False)
    tr = make_trainer(
        algo, "lego-2x2", cfg, tc, env_options={"action_mode": action_mode, "horizon": 10}, out_dir=tmp_path
    )
    assert (tr.scaling.obs_dim, tr.scaling.act_dim) == (30, act_dim)
    rows = tr.train()
    assert [r["env_steps"] for r in rows] == [10, 20, 30]
    assert rows[-1]["updates"] == 30 - 15 + 1
    # Reward is minus the paper's cost: negative, small per step.
    assert all(-10 * 1.0 < r["return"] < 0 for r in rows)
    assert all(math.isfinite(r["critic_loss"]) for r in rows[1:])
    assert all(r["success"] in (True, False) for r in rows)
    with open(tmp_path / "progress.csv", newline="") as f:
        csv_rows = list(csv.DictReader(f))
    assert [r["eval_success"] != "" for r in csv_rows] == [False, True, True]
    assert all(r["success"] in ("0", "1") for r in csv_rows)
    assert (tmp_path / "checkpoint.pt").exists()
    # The same seed gives the same first rollouts.
    again = make_trainer(
        algo,
        "lego-2x2",
        cfg,
        TrainConfig(rollouts=2, seed=1, eval_every=0, eval_episodes=1, progress=False),
        env_options={"action_mode": action_mode, "horizon": 10},
    ).train()
    assert [r["return"] for r in again] == [r["return"] for r in rows[:2]]
