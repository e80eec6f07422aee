"""R_1: the semi-supervisor's samples (s_i, a_i, Q_i^to), a ring buffer like R_2
(:class:`gddpg.rl.buffer.RingBuffer`)."""

from __future__ import annotations

import numpy as np
import torch

from gddpg.rl.buffer import RingBuffer


class SupervisionBuffer(RingBuffer):
    """R_1: the semi-supervisor's (s_i, a_i, Q_i^to), a FIFO of fixed capacity sampled uniformly.

    Alg. 1 line 11 fills it with the final trajectory distribution's samples;
    line 18 draws the N_to samples of eqs. (15)-(16) from it.

    Args:
        obs_dim: observation size (normalized observations are stored).
        act_dim: action size (normalized actions).
        capacity: |R_1| in transitions.
    """

    def __init__(self, obs_dim: int, act_dim: int, capacity: int):
        super().__init__({"obs": (obs_dim,), "act": (act_dim,), "q": ()}, capacity, "r1_size")

    def add(self, obs: np.ndarray, act: np.ndarray, q: np.ndarray) -> None:
        """Add n transitions: ``obs`` (n, dO), ``act`` (n, dU), ``q`` (n,) (finite and within float32, else ValueError
        and nothing added)."""
        q = np.asarray(q, dtype=float)
        bad = ~np.isfinite(q) | (np.abs(q) > np.finfo(np.float32).max)
        if bad.any():
            raise ValueError(
                f"supervision values must be finite float32 numbers; {int(bad.sum())} of {q.size} are not "
                f"(e.g. {q[bad][0]:.3g})"
            )
        self.add_rows(obs=obs, act=act, q=q)

    def sample(self, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``n`` samples (s_i, a_i, Q_i^to) drawn uniformly with replacement."""
        return self.sample_rows(n)


__all__ = ["SupervisionBuffer"]
