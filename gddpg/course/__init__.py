"""The notebooks as a course: fast mode, hidden reference solutions, checks, sweep plumbing.

A notebook exercise is a function stub (a cell tagged ``exercise``) raising
``NotImplementedError("exercise: ...")`` and a check cell (tagged ``check``)::

    my_critic_target = course.attempt(my_critic_target, "critic_target")
    checks.critic_target(my_critic_target)

:func:`attempt` returns the learner's function unchanged, unless the
environment variable ``GDDPG_SOLUTIONS=1`` is set (``make test`` sets it):
then it returns the reference solution of :mod:`gddpg.course.solutions`, so
the notebook runs end to end. The checks (:mod:`gddpg.course.checks`) run the
function on randomized inputs where every term matters, compare it with the
reference, and raise :class:`ExerciseNotDone` (the stub is untouched: the
message says what to write) or :class:`ExerciseWrong` (naming the wrong term).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

FAST_STAMP = "FAST mode: budgets shrunk, not a result"


class ExerciseNotDone(AssertionError):
    """The exercise stub still raises NotImplementedError: write the function (the message says what)."""


class ExerciseWrong(AssertionError):
    """The learner's function disagrees with the reference; the message names the wrong term."""


def fast_mode() -> bool:
    """True when the environment variable FAST is 1 (every budget shrunk: the test suite runs the notebooks so)."""
    return os.environ.get("FAST") == "1"


def solutions_enabled() -> bool:
    """True when GDDPG_SOLUTIONS=1: exercises use the reference solutions of :mod:`gddpg.course.solutions`."""
    return os.environ.get("GDDPG_SOLUTIONS") == "1"


def attempt(fn: Callable, name: str) -> Callable:
    """The function a check should test: ``fn`` (the learner's), or with GDDPG_SOLUTIONS=1 the reference ``name``."""
    if not solutions_enabled():
        return fn
    from gddpg.course import solutions

    ref = getattr(solutions, name)
    print(f"GDDPG_SOLUTIONS=1: checking the reference solution of '{name}' instead of your {getattr(fn, '__name__', 'function')}")
    return ref


def repo_root(start: Path | None = None) -> Path:
    """The repository root (the folder holding pyproject.toml), from the notebook folder or the root itself."""
    here = Path.cwd() if start is None else Path(start)
    for p in (here, *here.parents):
        if (p / "pyproject.toml").is_file() and (p / "gddpg").is_dir():
            return p
    return Path(__file__).resolve().parents[2]


_STAMPING = {"on": False}


def stamp_figure(fig: Any) -> None:
    """Write the fast-mode warning across the bottom of a matplotlib figure (once)."""
    if getattr(fig, "_gddpg_fast_stamp", False):
        return
    fig.text(0.5, 0.005, FAST_STAMP, ha="center", va="bottom", fontsize=9, color="crimson", alpha=0.9)
    fig._gddpg_fast_stamp = True


@contextlib.contextmanager
def unstamped() -> Iterator[None]:
    """Figures created inside are not stamped in fast mode: for figures of shipped results, which fast mode does not shrink."""
    before = _STAMPING.get("paused", False)
    _STAMPING["paused"] = True
    try:
        yield
    finally:
        _STAMPING["paused"] = before


def setup(threads: int = 1) -> bool:
    """Notebook start-up: one torch thread, and in fast mode every new matplotlib figure stamped. Returns FAST."""
    fast = fast_mode()
    try:
        import torch

        torch.set_num_threads(threads)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    if fast and not _STAMPING["on"]:
        import matplotlib.pyplot as plt

        original = plt.figure

        def figure(*args: Any, **kwargs: Any):
            fig = original(*args, **kwargs)
            if not _STAMPING.get("paused"):
                stamp_figure(fig)
            return fig

        figure.__doc__ = original.__doc__
        plt.figure = figure  # plt.subplots, plt.plot and gddpg.experiments.plots all create figures through it
        _STAMPING["on"] = True
    print("FAST mode: budgets shrunk, every figure below is stamped 'not a result'" if fast else "full mode: full budgets")
    return fast


__all__ = ["FAST_STAMP", "ExerciseNotDone", "ExerciseWrong", "attempt", "fast_mode", "repo_root", "setup", "solutions_enabled", "stamp_figure", "unstamped"]
