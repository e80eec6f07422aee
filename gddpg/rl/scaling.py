"""Observation and action scaling between an env's spaces and the networks' normalized units."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np


class Scaling:
    """Affine maps env ⇄ network units.

    Observations: each dimension with finite bounds [lo, hi] is mapped to
    [-1, 1]; unbounded dimensions pass through (the assembly env already
    divides each block by a typical magnitude). Actions: the networks act in
    [-1, 1]^m, mapped to the env's Box bounds.

    Args:
        observation_space: a 1-D ``gymnasium.spaces.Box``.
        action_space: a 1-D bounded ``gymnasium.spaces.Box``.
    """

    def __init__(self, observation_space: gym.Space, action_space: gym.Space):
        if not isinstance(observation_space, gym.spaces.Box) or len(observation_space.shape) != 1:
            raise ValueError(f"observation_space must be a 1-D Box; got {observation_space!r}")
        if (
            not isinstance(action_space, gym.spaces.Box)
            or len(action_space.shape) != 1
            or not np.all(np.isfinite(action_space.low))
            or not np.all(np.isfinite(action_space.high))
        ):
            raise ValueError(f"action_space must be a bounded 1-D Box; got {action_space!r}")
        lo, hi = observation_space.low.astype(np.float64), observation_space.high.astype(np.float64)
        finite = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        lo, hi = np.where(finite, lo, -1.0), np.where(finite, hi, 1.0)  # unbounded dims: identity
        self.obs_center, self.obs_half = (hi + lo) / 2, (hi - lo) / 2
        self.act_low = action_space.low.astype(np.float64)
        self.act_high = action_space.high.astype(np.float64)
        self.obs_dim, self.act_dim = observation_space.shape[0], action_space.shape[0]

    def obs(self, obs: np.ndarray) -> np.ndarray:
        """Env observation → network units (float32)."""
        return ((np.asarray(obs, dtype=np.float64) - self.obs_center) / self.obs_half).astype(np.float32)

    def action(self, a: np.ndarray) -> np.ndarray:
        """Network action in [-1, 1] → env action (float32, within bounds)."""
        a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
        return (self.act_low + (a + 1.0) * 0.5 * (self.act_high - self.act_low)).astype(np.float32)

    def state_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k).copy() for k in ("obs_center", "obs_half", "act_low", "act_high")}


def policy_fn(agent: Any, scaling: Scaling) -> Callable[[np.ndarray], np.ndarray]:
    """The agent's deterministic policy (its mean action, no exploration) as a function env observation -> env action.

    Args:
        agent: an :class:`gddpg.rl.base.Agent` (its ``act(obs, deterministic=True)``).
        scaling: the agent's observation/action scaling.
    """

    def policy(obs: np.ndarray) -> np.ndarray:
        return scaling.action(agent.act(scaling.obs(obs), deterministic=True))

    return policy
