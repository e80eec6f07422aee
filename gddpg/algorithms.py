"""Every algorithm the commands offer, in one table above the learners (:mod:`gddpg.rl`, :mod:`gddpg.guided`).

The learner packages register their own agents (:func:`gddpg.rl.base.register`)
and trainers (:func:`gddpg.rl.trainer.register_trainer`) when imported; this
module imports them all, so a name from the command line, a sweep entry or a
checkpoint finds its agent and its training loop. ``gddpg train``,
``gddpg sweep``, ``evaluate``, ``replay``, ``adapt`` and the notebooks go
through here; :mod:`gddpg.rl` itself names only its own algorithms.
:func:`configure` builds a run's config and env options under a named
setting of :mod:`gddpg.presets`.

>>> from gddpg.algorithms import make_trainer
>>> make_trainer("guided-ddpg", "lego-2x2", out_dir="runs/g").train()  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
import os
from typing import Any

from gddpg.presets import DEFAULT_PRESET, get_preset

# the modules whose import registers an algorithm (name -> agent, and the trainer where it has its own)
MODULES = ("gddpg.rl.ddpg", "gddpg.rl.td3", "gddpg.rl.sac", "gddpg.guided")


def load_algorithms() -> dict[str, type]:
    """Import every algorithm module; the registry, name -> agent class (``ddpg``, ``guided-ddpg``, ``sac``, ``td3``)."""
    from gddpg.rl.base import ALGORITHMS

    for m in MODULES:
        importlib.import_module(m)
    return ALGORITHMS


def get_algorithm(name: str) -> type:
    """The agent class of algorithm ``name`` (ValueError naming the choices otherwise)."""
    load_algorithms()
    from gddpg.rl.base import get_algorithm as get

    return get(name)


def variants() -> dict[str, tuple[str, dict[str, Any]]]:
    """Named config variants, name -> (algorithm, config overrides): Fig. 5's guided-DDPG variants (:data:`gddpg.guided.VARIANTS`)."""
    from gddpg.guided import VARIANTS

    return {name: ("guided-ddpg", dict(overrides)) for name, overrides in VARIANTS.items()}


def resolve(name: str) -> tuple[str, dict[str, Any]]:
    """(algorithm, config overrides) of an algorithm or a variant name (ValueError naming both kinds otherwise)."""
    registry = load_algorithms()
    if name in registry:
        return name, {}
    named = variants()
    if name in named:
        algo, overrides = named[name]
        return algo, dict(overrides)
    raise ValueError(f"unknown algorithm or variant {name!r}; algorithms are {', '.join(sorted(registry))}, variants {', '.join(v for v in named if v not in registry)}")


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
    return get_algorithm(algo).config_cls().replace(**{**chosen.config_overrides(algo), **(overrides or {})}), chosen.env(env_options)


def make_trainer(algo: str, task: str, config: Any = None, train: Any = None, env_options: dict[str, Any] | None = None, out_dir: str | os.PathLike | None = None) -> Any:
    """The trainer of ``algo`` (its own loop where it registered one); arguments as :class:`gddpg.rl.trainer.Trainer`."""
    load_algorithms()
    from gddpg.rl.trainer import make_trainer as make

    return make(algo, task, config, train, env_options, out_dir)


def start_or_resume(algo: str, task: str, overrides: dict[str, Any], train: Any, env_options: dict[str, Any] | None, directory: str | os.PathLike) -> Any:
    """The trainer of a run in ``directory``: resumed from its checkpoint.pt if there is one (exactly; ``train`` may extend it), else a new one.

    The one place that decides between the two (``gddpg sweep``, locally and on Ray, goes through it).

    Args:
        algo: the algorithm of a new run.
        task: its task.
        overrides: config field -> value, on the algorithm's default config (validated for a new run only).
        train: the loop's settings (:class:`gddpg.rl.config.TrainConfig`).
        env_options: keyword arguments of ``gddpg.make_env``.
        directory: the run directory.
    """
    from pathlib import Path

    load_algorithms()
    from gddpg.rl.trainer import Trainer

    if (Path(directory) / "checkpoint.pt").exists():
        return Trainer.from_checkpoint(directory, train=train)
    return make_trainer(algo, task, get_algorithm(algo).config_cls().replace(**overrides), train, env_options, directory)


def load_agent(path: str | os.PathLike) -> tuple[Any, Any, dict[str, Any]]:
    """:func:`gddpg.rl.trainer.load_agent` for a checkpoint of any algorithm here."""
    load_algorithms()
    from gddpg.rl.trainer import load_agent as load

    return load(path)


__all__ = ["MODULES", "configure", "get_algorithm", "load_agent", "load_algorithms", "make_trainer", "resolve", "start_or_resume", "variants"]
