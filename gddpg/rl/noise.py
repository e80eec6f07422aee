"""Exploration noise for deterministic policies (DDPG, TD3).

Both processes draw from their own ``numpy.random.Generator``, so a run's
noise sequence depends only on the seed and is saved in checkpoints.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gddpg.validation import check_choice, check_number


class GaussianNoise:
    """Independent N(0, σ²) noise on every step (TD3's exploration, Fujimoto et al. 2018: σ = 0.1).

    Args:
        dim: action size.
        sigma: standard deviation, in normalized action units ([-1, 1]).
        seed: seed of the noise generator.
    """

    def __init__(self, dim: int, sigma: float = 0.1, seed: int = 0):
        check_number("noise sigma", sigma, 0.0, 10.0)
        self.dim, self.sigma = int(dim), float(sigma)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        """Start of a rollout (nothing to reset for white noise)."""

    def __call__(self) -> np.ndarray:
        return self.sigma * self.rng.standard_normal(self.dim)

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]


class OrnsteinUhlenbeckNoise:
    """Ornstein-Uhlenbeck process x ← x + θ(μ - x)dt + σ√dt N(0, I) (DDPG's exploration, Alg. 1 line 13).

    Lillicrap et al. (2016) use θ = 0.15, σ = 0.2 with dt = 1 (one step per
    control step); x restarts at μ = 0 at every rollout.

    Args:
        dim: action size.
        sigma: diffusion σ, in normalized action units.
        theta: mean-reversion rate θ.
        dt: time step of the discretization.
        seed: seed of the noise generator.
    """

    def __init__(self, dim: int, sigma: float = 0.2, theta: float = 0.15, dt: float = 1.0, seed: int = 0):
        check_number("noise sigma", sigma, 0.0, 10.0)
        check_number("ou_theta", theta, 0.0, 100.0)
        check_number("ou_dt", dt, 0.0, 100.0, lo_open=True)
        self.dim, self.sigma, self.theta, self.dt = int(dim), float(sigma), float(theta), float(dt)
        self.rng = np.random.default_rng(seed)
        self.x = np.zeros(self.dim)

    def reset(self) -> None:
        self.x = np.zeros(self.dim)

    def __call__(self) -> np.ndarray:
        self.x = (
            self.x
            - self.theta * self.x * self.dt
            + self.sigma * math.sqrt(self.dt) * self.rng.standard_normal(self.dim)
        )
        return self.x.copy()

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "x": self.x.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.x = np.array(state["x"], dtype=np.float64)


NOISES = {"gaussian": GaussianNoise, "ou": OrnsteinUhlenbeckNoise}
NOISE_KINDS = ("ou", "gaussian", "none")  # the ``noise`` option of the configs that explore with make_noise


def make_noise(
    kind: str, dim: int, sigma: float, seed: int, theta: float = 0.15
) -> GaussianNoise | OrnsteinUhlenbeckNoise | None:
    """Exploration noise by name: "ou", "gaussian" or "none" (returns None)."""
    check_choice("noise", kind, NOISE_KINDS)
    if kind == "none":
        return None
    if kind == "ou":
        return OrnsteinUhlenbeckNoise(dim, sigma=sigma, theta=theta, seed=seed)
    return GaussianNoise(dim, sigma=sigma, seed=seed)
