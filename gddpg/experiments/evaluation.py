"""Deterministic evaluation of a checkpoint's policy or a baseline controller on an env, as
``gddpg evaluate`` reports it.

The policy (no exploration noise) runs K episodes reset from fixed seeds:
mean return, success rate and (on the assembly tasks) the mean final
insertion depth, time to seat and peak force. :func:`checkpoint_env` and
:func:`evaluate_checkpoint` are the shared logic of ``gddpg evaluate``,
``gddpg adapt`` (:mod:`gddpg.experiments.adapt`, each of its conditions)
and notebook 06.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gddpg.sim.options import HONEST_IMPACT_SPEED
from gddpg.validation import check_count

BASELINES = ("spiral",)  # controllers that `evaluate` and `adapt` run in place of a checkpoint


@dataclass
class Evaluation:
    """What ``gddpg evaluate`` reports for one env: mean return, success rate, mean final depth, time to seat, peak
    force."""

    episodes: int
    mean_return: float
    success_rate: float | None  # None when the env does not report success
    mean_depth_mm: float | None  # None when the env does not report insertion_depth
    final_infos: list[dict] = field(default_factory=list, repr=False)  # each episode's last info
    mean_time_to_seat_s: float | None = None  # over the episodes that seated (None: none did, or not reported)
    median_peak_force: float | None = None  # median over episodes of each one's peak wrist force, N
    median_impact_speed: float | None = None  # median over the episodes that touched of their fastest arrival, m/s
    hard_impacts: int | None = None  # episodes that arrived faster than the contact model's honest speed


def summarize(episodes: int, mean_return: float, success: float | None, finals: list[dict]) -> Evaluation:
    """An :class:`Evaluation` from the episodes' last infos (the assembly env's episode statistics where present)."""
    first = finals[0] if finals else {}
    depth = 1e3 * sum(f["insertion_depth"] for f in finals) / len(finals) if "insertion_depth" in first else None
    seated = [f["time_to_seat"] for f in finals if f.get("time_to_seat") is not None]
    force = float(np.median([f["peak_force"] for f in finals])) if "peak_force" in first else None
    impacts = [f["impact_speed"] for f in finals if f.get("impact_speed") is not None]
    hard = sum(v > HONEST_IMPACT_SPEED for v in impacts) if "impact_speed" in first else None
    return Evaluation(
        episodes,
        mean_return,
        success,
        depth,
        finals,
        float(np.mean(seated)) if seated else None,
        force,
        float(np.median(impacts)) if impacts else None,
        hard,
    )


def check_episodes(episodes: Any) -> int:
    """``episodes`` if it is an integer >= 1, else ValueError naming the option
    (:func:`gddpg.validation.check_count`)."""
    return check_count("episodes", episodes)


def checkpoint_env(task: str, options: dict[str, Any], scaling: Any) -> Any:
    """``make_env(task, **options)``, checked to have the observation/action sizes the checkpoint's policy needs.

    Args:
        task: task name or Gymnasium id.
        options: env options (the env validates them: ValueError naming the option).
        scaling: the checkpoint's :class:`gddpg.rl.scaling.Scaling` (from :func:`gddpg.algorithms.load_agent`).
    """
    from gddpg.rl.scaling import Scaling
    from gddpg.sim.env import make_task_env

    env = make_task_env(task, options)
    if (
        Scaling(env.observation_space, env.action_space).obs_dim != scaling.obs_dim
        or env.action_space.shape[0] != scaling.act_dim
    ):
        env.close()
        raise ValueError(
            f"task {task!r} has observation/action sizes other than the checkpoint's ({scaling.obs_dim}, "
            f"{scaling.act_dim})"
        )
    return env


def evaluate_checkpoint(agent: Any, scaling: Any, env: Any, episodes: int, seed: int) -> Evaluation:
    """Run :func:`gddpg.rl.episodes.evaluate_policy` and summarize it as ``gddpg evaluate`` prints it.

    Args:
        agent: the checkpoint's agent.
        scaling: its observation/action scaling.
        env: the env to evaluate on (see :func:`checkpoint_env`).
        episodes: number of episodes, >= 1.
        seed: seed of the episodes' resets.
    """
    from gddpg.rl.episodes import evaluate_policy

    finals: list[dict] = []
    mean_return, success = evaluate_policy(agent, env, scaling, check_episodes(episodes), seed, final_infos=finals)
    return summarize(episodes, mean_return, success, finals)


def make_baseline(name: str, env: Any) -> Any:
    """The controller ``name`` (one of :data:`BASELINES`) for ``env``: a callable obs -> action with ``reset()``."""
    if name == "spiral":
        from gddpg.sim.spiral import SpiralSearch

        return SpiralSearch(env.unwrapped)
    raise ValueError(f"baseline must be one of {', '.join(BASELINES)}; got {name!r}")


def evaluate_baseline(name: str, env: Any, episodes: int, seed: int) -> Evaluation:
    """Like :func:`evaluate_checkpoint` for a baseline controller: the same episode seeds, reset with every episode."""
    from gddpg.rl.episodes import episode_seed

    policy = make_baseline(name, env)
    returns, finals = [], []
    for i in range(check_episodes(episodes)):
        obs, info = env.reset(seed=episode_seed(seed, 1, i))
        policy.reset()
        ret, done = 0.0, False
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            ret, done = ret + float(r), term or trunc
        returns.append(ret)
        finals.append(info)
    success = float(np.mean([bool(f["success"]) for f in finals])) if "success" in finals[0] else None
    return summarize(episodes, float(np.mean(returns)), success, finals)
