"""Replay buffer (the paper's R_2) that bootstraps through time limits but not through termination.

A transition stores ``done = terminated`` only. An episode that ends because
the time limit ran out (``truncated``) is not a terminal state of the MDP:
its last transition keeps ``done = 0`` so the critic target (eq. 2)
y = r + γ (1 - done) Q'(s', u'(s')) still bootstraps from the true final
observation s' (Pardo et al., "Time Limits in Reinforcement Learning", 2018).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

from gddpg.validation import check_number


class Batch(NamedTuple):
    """A minibatch of transitions (float32 tensors; ``rew`` and ``done`` have shape (batch,))."""

    obs: torch.Tensor
    act: torch.Tensor
    rew: torch.Tensor
    next_obs: torch.Tensor
    done: torch.Tensor


class RingBuffer:
    """Fixed-capacity FIFO of rows of named float32 fields, sampled uniformly with replacement.

    The storage of :class:`ReplayBuffer` (R_2), and of any other buffer of
    fixed rows an algorithm keeps (a supervisor's samples, say).

    Args:
        fields: name -> shape of one row of that field (``()`` for a scalar).
        capacity: maximum number of rows; the oldest is overwritten first.
        name: the option the capacity comes from (named by the error when it is out of range).

    Sampling draws indices with torch's global generator (one ``torch.randint``
    call per :meth:`sample`), which the trainer seeds and saves in checkpoints.
    """

    def __init__(self, fields: dict[str, tuple[int, ...]], capacity: int, name: str = "capacity"):
        check_number(name, capacity, 1, 1 << 31, integer=True)
        self.fields, self.capacity = tuple(fields), int(capacity)
        # torch.empty does not touch the pages, so a 1e6 buffer costs memory only as it fills.
        for k, shape in fields.items():
            setattr(self, k, torch.empty((self.capacity, *shape), dtype=torch.float32))
        self.pos, self.size = 0, 0

    def __len__(self) -> int:
        return self.size

    def add_rows(self, **rows: np.ndarray) -> None:
        """Append n rows at once: one (n, *shape) array per field (float32 on storage); the oldest are overwritten
        past capacity."""
        arrays = [torch.as_tensor(np.asarray(rows[k]), dtype=torch.float32) for k in self.fields]
        n = len(arrays[0])
        if n > self.capacity:  # only the last `capacity` rows survive, as if added one by one
            arrays, self.pos = [a[n - self.capacity :] for a in arrays], (self.pos + n - self.capacity) % self.capacity
            n = self.capacity
        idx = (self.pos + torch.arange(n)) % self.capacity
        for k, a in zip(self.fields, arrays, strict=True):
            getattr(self, k)[idx] = a
        self.pos = (self.pos + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample_indices(self, n: int) -> torch.Tensor:
        """``n`` row indices drawn uniformly with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return torch.randint(0, self.size, (n,))

    def sample_rows(self, n: int) -> tuple[torch.Tensor, ...]:
        """``n`` rows drawn uniformly with replacement: one tensor per field, in ``fields`` order.

        ``index_select`` copies the same rows as ``field[idx]`` at about half the
        per-call cost (advanced indexing sets up a general gather each time).
        """
        idx = self.sample_indices(n)
        return tuple(torch.index_select(getattr(self, k), 0, idx) for k in self.fields)

    def state_dict(self) -> dict[str, Any]:
        """The filled part only (a checkpoint of a small run stays small)."""
        n = self.size
        return {
            "capacity": self.capacity,
            "pos": self.pos,
            "size": n,
            **{k: getattr(self, k)[:n].clone() for k in self.fields},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state.get("capacity", self.capacity) != self.capacity:
            raise ValueError(f"buffer_size must match the checkpoint's ({state['capacity']}); got {self.capacity}")
        n = state["size"]
        for k in self.fields:
            getattr(self, k)[:n] = state[k]
        self.pos, self.size = int(state["pos"]), int(n)


class ReplayBuffer(RingBuffer):
    """The paper's R_2: transitions (s, a, r, s', done), sampled uniformly with replacement.

    Args:
        obs_dim: observation size (normalized observations are stored).
        act_dim: action size (normalized actions in [-1, 1] are stored).
        capacity: maximum number of transitions; the oldest is overwritten first.

    Sampling draws indices with torch's global generator, which the trainer
    seeds and saves in checkpoints.
    """

    def __init__(self, obs_dim: int, act_dim: int, capacity: int):
        super().__init__(
            {"obs": (obs_dim,), "act": (act_dim,), "rew": (), "next_obs": (obs_dim,), "done": ()},
            capacity,
            "buffer_size",
        )
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)

    def add(
        self,
        obs: np.ndarray,
        act: np.ndarray,
        rew: float,
        next_obs: np.ndarray,
        terminated: bool,
        truncated: bool = False,
    ) -> None:
        """Store one transition.

        Args:
            obs: observation s_t.
            act: action a_t actually applied (normalized, noise included).
            rew: reward r_t.
            next_obs: observation s_{t+1} returned by ``step`` (the true last one on truncation).
            terminated: the MDP reached a terminal state: the target does not bootstrap.
            truncated: the episode was cut by a time limit: ignored for the target,
                which still bootstraps (accepted so callers can pass ``step``'s flags as they are).
        """
        i = self.pos
        self.obs[i] = torch.from_numpy(np.asarray(obs, dtype=np.float32))
        self.act[i] = torch.from_numpy(np.asarray(act, dtype=np.float32))
        self.rew[i] = float(rew)
        self.next_obs[i] = torch.from_numpy(np.asarray(next_obs, dtype=np.float32))
        self.done[i] = 1.0 if terminated else 0.0
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement."""
        return Batch(*self.sample_rows(batch_size))  # fields are declared in Batch's order
