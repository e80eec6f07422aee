"""Episodes of a policy: their reset seeds, a rollout's safety statistics, and the deterministic evaluation.

Every episode of a run is reset with :func:`episode_seed` (training stream 0,
evaluation stream 1), so an evaluation of the same agent on the same seed
meets the same episodes wherever it runs: the training loop
(:meth:`gddpg.rl.trainer.Trainer.evaluate`), ``gddpg evaluate``, the notebooks.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from gddpg.rl.base import Agent
from gddpg.rl.scaling import Scaling, policy_fn


def episode_seed(seed: int, stream: int, index: int) -> int:
    """Reset seed of episode ``index`` of ``stream`` (0: training, 1: evaluation) of a run seeded ``seed``."""
    return int(np.random.SeedSequence([seed, stream, index]).generate_state(1)[0])


def evaluate_policy(
    agent: Agent, env: gym.Env, scaling: Scaling, episodes: int, seed: int = 0, final_infos: list[dict] | None = None
) -> tuple[float, float | None]:
    """Mean return and success rate of the deterministic policy over ``episodes`` seeded episodes.

    Args:
        agent: the agent (its ``act(obs, deterministic=True)`` is used).
        env: the env to run (reset with seeds ``episode_seed(seed, 1, i)``).
        scaling: the agent's observation/action scaling.
        episodes: number of episodes, >= 1.
        seed: the run's seed.
        final_infos: if given, each episode's last ``info`` is appended to it
            (e.g. the assembly env's ``insertion_depth``).

    Returns:
        (mean return, fraction of episodes whose last step reports
        ``info["success"]``, or None when the env does not report success).
    """
    returns, successes = [], []
    policy = policy_fn(agent, scaling)
    for i in range(episodes):
        obs, info = env.reset(seed=episode_seed(seed, 1, i))
        ret, done = 0.0, False
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            ret += float(r)
            done = term or trunc
        returns.append(ret)
        if final_infos is not None:
            final_infos.append(info)
        if "success" in info:
            successes.append(bool(info["success"]))
    return float(np.mean(returns)), (float(np.mean(successes)) if successes else None)


def episode_stats(info: dict[str, Any]) -> dict[str, Any]:
    """A rollout's peak tool force (N), peak TCP speed (m/s), fastest arrival at the fixture or table (m/s; blank: it
    touched nothing) and the protective-stop limit it crossed first (blank: none), from its last ``info``."""
    stop = info.get("protective_stop")
    return {
        "peak_force": info.get("peak_force"),
        "peak_speed": info.get("peak_speed"),
        "impact_speed": info.get("impact_speed"),
        "protective_stop": stop["limit"] if stop else None,
    }
