"""Typed hyperparameter configs shared by every algorithm, with validation.

Each algorithm declares one dataclass (``DDPGConfig``, ``TD3Config``,
``SACConfig``) that inherits the fields below and declares only its own
fields and the defaults it changes; every default and its source are
documented where they are declared. ``TrainConfig`` holds the training
loop's settings (budget, evaluation, checkpoints), which are not
hyperparameters of the learner, and the name of the preset the run's config
came from.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Any

from gddpg.validation import check_number


@dataclass
class AgentConfig:
    """Fields every off-policy actor-critic here shares; the defaults are rlkit's SAC (Haarnoja et al. 2018).

    Args:
        hidden_sizes: widths of the hidden layers of actor and critic MLPs.
        gamma: discount of future reward (eq. 2's γ).
        tau: soft target update rate (eq. 5's δ; the paper's Sec. IV-A calls it γ).
        batch_size: transitions per gradient update (eq. 2's N_dd).
        buffer_size: replay buffer capacity in transitions (the paper's R_2).
        actor_lr: Adam learning rate of the actor (eq. 4's α).
        critic_lr: Adam learning rate of the critic(s).
        learning_starts: env steps of uniform random actions before learning starts.
        updates_per_step: gradient updates per env step once learning has started.
    """

    hidden_sizes: tuple[int, ...] = (256, 256)
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    buffer_size: int = 1_000_000
    actor_lr: float = 3e-4
    critic_lr: float = 3e-4
    learning_starts: int = 1000
    updates_per_step: int = 1

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field outside its allowed range."""
        if (
            not isinstance(self.hidden_sizes, tuple)
            or not self.hidden_sizes
            or not all(isinstance(h, int) and not isinstance(h, bool) and 1 <= h <= 65536 for h in self.hidden_sizes)
        ):
            raise ValueError(
                f"hidden_sizes must be a non-empty tuple of integers in [1, 65536]; got {self.hidden_sizes!r}"
            )
        check_number("gamma", self.gamma, 0.0, 1.0)
        check_number("tau", self.tau, 0.0, 1.0, lo_open=True)
        check_number("batch_size", self.batch_size, 1, 1 << 20, integer=True)
        check_number("buffer_size", self.buffer_size, 1, 1 << 31, integer=True)
        check_number("actor_lr", self.actor_lr, 0.0, 1.0, lo_open=True)
        check_number("critic_lr", self.critic_lr, 0.0, 1.0, lo_open=True)
        check_number("learning_starts", self.learning_starts, 0, 1 << 40, integer=True)
        check_number("updates_per_step", self.updates_per_step, 0, 1000, integer=True)

    def replace(self, **changes: Any):
        """A validated copy with ``changes`` applied (unknown names raise ``ValueError``)."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ValueError(
                f"{type(self).__name__} has no option {', '.join(unknown)}; options are {', '.join(sorted(names))}"
            )
        new = dataclasses.replace(self, **changes)
        new.validate()
        return new

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]):
        kw = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        cfg = cls(**kw)
        cfg.validate()
        return cfg


@dataclass
class TrainConfig:
    """Settings of the training loop (:class:`gddpg.rl.trainer.Trainer`).

    Args:
        rollouts: stop after this many training episodes (the paper counts rollouts).
        max_env_steps: also stop once this many env steps were taken (0: no limit).
        seed: seeds networks, replay sampling, exploration and every episode's reset.
        eval_every: run a deterministic evaluation every this many rollouts (0: only at the end).
        eval_episodes: episodes per evaluation (each reset from a fixed seed, the same every time).
        checkpoint_every: save ``checkpoint.pt`` every this many rollouts (0: only at the end).
        keep_checkpoints: also keep ``checkpoint_NNNNNN.pt`` for each save.
        progress: show a tqdm progress bar.
        threads: torch CPU threads (``torch.set_num_threads``); 0 leaves torch's choice.
        preset: the named setting (:mod:`gddpg.presets`) the run's config and env options were built from
            ("paper": the defaults). Recorded in checkpoints, so that a resume keeps it.
    """

    rollouts: int = 100
    max_env_steps: int = 0
    seed: int = 0
    eval_every: int = 10
    eval_episodes: int = 5
    checkpoint_every: int = 50
    keep_checkpoints: bool = False
    progress: bool = True
    threads: int = 1
    preset: str = "paper"

    def validate(self) -> None:
        check_number("rollouts", self.rollouts, 0, 1 << 40, integer=True)
        check_number("max_env_steps", self.max_env_steps, 0, 1 << 40, integer=True)
        check_number("seed", self.seed, 0, 2**32 - 1, integer=True)
        check_number("eval_every", self.eval_every, 0, 1 << 40, integer=True)
        check_number("eval_episodes", self.eval_episodes, 1, 1 << 20, integer=True)
        check_number("checkpoint_every", self.checkpoint_every, 0, 1 << 40, integer=True)
        check_number("threads", self.threads, 0, 1024, integer=True)
        if not isinstance(self.preset, str) or not self.preset:
            raise ValueError(f"preset must be the name of a preset; got {self.preset!r}")


RETURN_BOUND_FROM_ENV = "env"  # a config's ``return_upper_bound``: the env's own bound, filled in by the trainer


def check_return_upper_bound(value: Any) -> None:
    """``return_upper_bound`` is a finite number, None (unknown) or ``"env"`` (the env's ``return_upper_bound``,
    where it declares one)."""
    if value is None or value == RETURN_BOUND_FROM_ENV:
        return
    if isinstance(value, str):
        raise ValueError(f"return_upper_bound must be a number, none or {RETURN_BOUND_FROM_ENV!r}; got {value!r}")
    check_number("return_upper_bound", value, -1e9, 1e9, unit=f" (none: unknown; {RETURN_BOUND_FROM_ENV!r}: the env's)")


def return_upper_bound(config: Any) -> float | None:
    """The clip of eq. (2)'s target a learner applies: its config's number, or None (``"env"`` not filled in by a
    trainer: no clip)."""
    bound = getattr(config, "return_upper_bound", None)
    return None if bound == RETURN_BOUND_FROM_ENV else bound


def with_env_bounds(config: Any, env: Any) -> Any:
    """``config`` with ``return_upper_bound="env"`` replaced by the env's ``return_upper_bound`` (None where it has
    none).

    The assembly env declares 0: every reward is -cost <= 0, so no return, and no Q-value, is above 0.
    """
    if getattr(config, "return_upper_bound", None) != RETURN_BOUND_FROM_ENV:
        return config
    return dataclasses.replace(
        config, return_upper_bound=getattr(getattr(env, "unwrapped", env), "return_upper_bound", None)
    )


def field_types(cls: type) -> dict[str, Any]:
    """Resolved type hints of a config dataclass's fields (for building CLI flags)."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


__all__ = ["AgentConfig", "TrainConfig", "check_number", "field", "field_types"]
