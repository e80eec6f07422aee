"""Every algorithm the commands offer, in one table above the learners (:mod:`gddpg.rl`, :mod:`gddpg.guided`).

:data:`ALGORITHMS` maps a name (``--algo``, a sweep entry, a checkpoint's
``algo``) to the algorithm's agent, trainer and config classes; the learner
packages take classes and look nothing up by name. Everything that starts
from a name goes through here: a new run (:func:`make_trainer`), the one
decision between resuming a run directory and starting it anew
(:func:`start_or_resume`: ``gddpg train``, ``gddpg sweep`` locally and on
Ray), a resumed run (:func:`resume`) and a checkpoint's agent
(:func:`load_agent`: ``evaluate``, ``replay``, ``adapt``, the notebooks).
:func:`configure` builds a run's config and env options under a named
setting of :mod:`gddpg.presets`.

>>> from gddpg.algorithms import make_trainer
>>> make_trainer("guided-ddpg", "lego-2x2", out_dir="runs/g").train()  # doctest: +SKIP

Imports of gddpg: guided, presets, rl, sim.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gddpg.guided import VARIANTS, GuidedDDPG, GuidedTrainer
from gddpg.presets import DEFAULT_PRESET, get_preset
from gddpg.rl.base import Agent
from gddpg.rl.checkpoint import check_algorithm, load_checkpoint
from gddpg.rl.config import AgentConfig, TrainConfig
from gddpg.rl.ddpg import DDPG
from gddpg.rl.sac import SAC
from gddpg.rl.scaling import Scaling
from gddpg.rl.td3 import TD3
from gddpg.rl.trainer import Trainer
from gddpg.sim.env import make_task_env


@dataclass(frozen=True)
class Algorithm:
    """One algorithm: the agent it trains and the loop that trains it (:class:`~gddpg.rl.trainer.Trainer` or its own).

    Args:
        agent_cls: the agent; its ``name`` is the algorithm's, its ``config_cls`` the config's.
        trainer_cls: the training loop its runs need (guided-DDPG's supervisor phases:
            :class:`~gddpg.guided.GuidedTrainer`).
    """

    agent_cls: type[Agent]
    trainer_cls: type[Trainer] = Trainer

    @property
    def name(self) -> str:
        """The name ``--algo`` takes and checkpoints record."""
        return self.agent_cls.name

    @property
    def config_cls(self) -> type[AgentConfig]:
        """The config class of the agent (its defaults: ``config_cls()``)."""
        return self.agent_cls.config_cls


# name -> the algorithm's classes: the one table of algorithms
ALGORITHMS: dict[str, Algorithm] = {
    a.name: a
    for a in (
        Algorithm(DDPG),
        Algorithm(TD3),
        Algorithm(SAC),
        Algorithm(GuidedDDPG, GuidedTrainer),
    )
}


def get_algorithm(name: str) -> Algorithm:
    """The algorithm called ``name`` (ValueError naming the choices otherwise)."""
    if name not in ALGORITHMS:
        raise ValueError(f"algo must be one of {', '.join(sorted(ALGORITHMS))}; got {name!r}")
    return ALGORITHMS[name]


def variants() -> dict[str, tuple[str, dict[str, Any]]]:
    """Named config variants, name -> (algorithm, config overrides): Fig. 5's guided-DDPG variants
    (:data:`gddpg.guided.VARIANTS`)."""
    return {name: ("guided-ddpg", dict(overrides)) for name, overrides in VARIANTS.items()}


def resolve(name: str) -> tuple[str, dict[str, Any]]:
    """(algorithm, config overrides) of an algorithm or a variant name (ValueError naming both kinds otherwise)."""
    if name in ALGORITHMS:
        return name, {}
    named = variants()
    if name in named:
        algo, overrides = named[name]
        return algo, dict(overrides)
    raise ValueError(
        f"unknown algorithm or variant {name!r}; algorithms are {', '.join(sorted(ALGORITHMS))}, variants "
        f"{', '.join(v for v in named if v not in ALGORITHMS)}"
    )


def configure(
    algo: str,
    preset: str = DEFAULT_PRESET,
    overrides: dict[str, Any] | None = None,
    env_options: dict[str, Any] | None = None,
) -> tuple[Any, dict[str, Any]]:
    """(config, env options) of a new run of ``algo`` under the named ``preset``, with the user's options over it.

    Args:
        algo: a registered algorithm.
        preset: a name of :data:`gddpg.presets.PRESETS` (ValueError naming the choices otherwise).
        overrides: config field -> value, applied over the preset's overrides (validated).
        env_options: keyword arguments of ``gddpg.make_env``, applied over the preset's.
    """
    chosen = get_preset(preset)
    return get_algorithm(algo).config_cls().replace(
        **{**chosen.config_overrides(algo), **(overrides or {})}
    ), chosen.env(env_options, algo)


def make_trainer(
    algo: str,
    task: str,
    config: AgentConfig | None = None,
    train: TrainConfig | None = None,
    env_options: dict[str, Any] | None = None,
    out_dir: str | os.PathLike | None = None,
) -> Trainer:
    """A new run of ``algo`` in its own training loop.

    Args:
        algo: the algorithm's name (:data:`ALGORITHMS`).
        task: a gddpg task name or a Gymnasium id.
        config: the algorithm's config; None for its defaults.
        train: the loop's settings; None for :class:`~gddpg.rl.config.TrainConfig`'s defaults.
        env_options: keyword arguments of ``gddpg.make_env``.
        out_dir: the run directory; None keeps nothing on disk.
    """
    algorithm = get_algorithm(algo)
    return algorithm.trainer_cls(algorithm.agent_cls, task, config, train, env_options, out_dir)


def resume(
    path: str | os.PathLike,
    train: TrainConfig | Mapping[str, Any] | None = None,
    *,
    algo: str | None = None,
    out_dir: str | os.PathLike | None = None,
    repair_log: bool = False,
) -> Trainer:
    """The run of a checkpoint, rebuilt to continue exactly (:meth:`gddpg.rl.trainer.Trainer.from_checkpoint` of its
    algorithm).

    Args:
        path: a checkpoint file, or a run directory holding ``checkpoint.pt``.
        train: the loop's settings for the continuation: a TrainConfig, or
            changes to the checkpoint's (``{"rollouts": 200}``); None keeps the
            checkpoint's. The seed stays the run's.
        algo: the algorithm the run must be (a ValueError naming both
            otherwise); None takes the checkpoint's.
        out_dir: where to continue logging; None: the checkpoint's directory.
        repair_log: keep a damaged ``progress.csv`` aside and rewrite it from the checkpoint's copy.
    """
    state = load_checkpoint(path)
    algorithm = get_algorithm(state["algo"] if algo is None else algo)
    if isinstance(train, Mapping):
        train = dataclasses.replace(TrainConfig(**state["train_config"]), **train)
    return algorithm.trainer_cls.from_checkpoint(path, algorithm.agent_cls, train, out_dir, repair_log, state=state)


def start_or_resume(
    algo: str,
    task: str,
    overrides: dict[str, Any],
    train: TrainConfig | Mapping[str, Any] | None,
    env_options: dict[str, Any] | None,
    directory: str | os.PathLike,
    *,
    init_from: str | os.PathLike | None = None,
    keep_replay: bool = False,
    repair_log: bool = False,
) -> Trainer:
    """The trainer of a run in ``directory``: resumed from its checkpoint.pt if there is one (exactly: :func:`resume`),
    else a new one.

    The one place that decides between the two: ``gddpg train`` (after
    checking that the directory holds what ``--resume`` says) and
    ``gddpg sweep`` go through it.

    Args:
        algo: the algorithm (a resumed run must be one).
        task: the task of a new run.
        overrides: config field -> value for a new run, on the algorithm's
            default config (or ``init_from``'s); validated for a new run only.
        train: the loop's settings: a TrainConfig, or changes to the
            defaults (new run) or to the checkpoint's (resumed run); None for
            either unchanged.
        env_options: keyword arguments of ``gddpg.make_env`` for a new run.
        directory: the run directory.
        init_from: a checkpoint of ``algo`` a new run starts from: its config
            (with ``overrides``) and its agent
            (:meth:`~gddpg.rl.trainer.Trainer.warm_start`).
        keep_replay: with ``init_from``, also its replay buffer.
        repair_log: for a resumed run, as :func:`resume`.
    """
    if (Path(directory) / "checkpoint.pt").exists():
        return resume(directory, train, algo=algo, repair_log=repair_log)
    given = dict(train) if isinstance(train, Mapping) else {} if train is None else dataclasses.asdict(train)
    source = None
    if init_from is None:
        train = dataclasses.replace(TrainConfig(), **given)
        config, env_options = configure(algo, train.preset, overrides, env_options)
    else:
        source = load_checkpoint(init_from)
        check_algorithm(source, algo, init_from)  # before its config is read as this algorithm's
        # its config already holds its preset's overrides: the new run keeps that preset and its env options
        recorded = TrainConfig(**source["train_config"]).preset
        if given.get("preset", recorded) != recorded:
            raise ValueError(
                f"checkpoint {str(init_from)!r} is a run of preset {recorded!r}, whose config a new run "
                f"starts from: it cannot start under preset {given['preset']!r}"
            )
        train = dataclasses.replace(TrainConfig(), **{**given, "preset": recorded})
        config = get_algorithm(algo).config_cls.from_dict(source["config"]).replace(**overrides)
        env_options = get_preset(recorded).env(env_options, algo)
    trainer = make_trainer(algo, task, config, train, env_options, directory)
    if source is not None:
        trainer.warm_start(init_from, keep_replay=keep_replay, state=source)
    return trainer


def load_agent(path: str | os.PathLike) -> tuple[Agent, Scaling, dict[str, Any]]:
    """The trained agent of a checkpoint (a full one or an exported policy), its scaling and the checkpoint's run
    description.

    Args:
        path: a checkpoint file (``checkpoint.pt``, ``best.pt``, an exported policy) or a run directory.

    Returns:
        (the agent, its :class:`~gddpg.rl.scaling.Scaling` on the checkpoint's task, the checkpoint's
        ``algo``, ``task``, ``env_options``, ``config``, ``train_config`` and ``counters``).
    """
    state = load_checkpoint(path)
    agent_cls = get_algorithm(state["algo"]).agent_cls
    env = make_task_env(state["task"], state["env_options"])
    scaling = Scaling(env.observation_space, env.action_space)
    env.close()
    agent = agent_cls(state["obs_dim"], state["act_dim"], agent_cls.config_cls.from_dict(state["config"]))
    agent.load_state_dict(state["agent"])
    info = {k: state[k] for k in ("algo", "task", "env_options", "config", "train_config", "counters")}
    return agent, scaling, info


__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "configure",
    "get_algorithm",
    "load_agent",
    "make_trainer",
    "resolve",
    "resume",
    "start_or_resume",
    "variants",
]
