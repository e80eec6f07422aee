"""The notebooks as a course: fast mode, hidden reference solutions, checks, sweep plumbing.

A notebook exercise is a function stub (a cell tagged ``exercise``) raising
``NotImplementedError("exercise: ...")``, whose message says what to write (never
the formula), and a check cell (tagged ``check``)::

    my_critic_target = course.attempt(my_critic_target, "critic_target")
    checks.check_critic_target(my_critic_target)

:func:`attempt` returns the learner's function, wrapped so that a cell calling
it while it is still the stub says "finish exercise N first" in one line;
with the environment variable ``GDDPG_SOLUTIONS=1`` (``make test`` sets it)
it returns the reference solution of :mod:`gddpg.course.solutions` instead,
so the notebook runs end to end. The checks (:mod:`gddpg.course.checks`) run
the function on randomized inputs where every term matters, compare it with
the reference, and raise :class:`ExerciseNotDone` (the stub is untouched) or
:class:`ExerciseWrong` (naming the wrong term, or showing got against
expected). Both render as one line in Jupyter.

Stuck? :func:`hint` gives a ladder of hints per exercise (level 3 is the
formula), and :func:`reveal` prints the reference solution's source.

Imports of gddpg: gddpg, algorithms, experiments, gps, guided, rl, sim.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

FAST_STAMP = "FAST mode: budgets shrunk, not a result"


class _OneLine(AssertionError):
    """An exercise's feedback: IPython shows it as one line, not a traceback through the checks."""

    def _render_traceback_(self) -> list[str]:
        # IPython calls this instead of formatting the traceback (IPython.core.interactiveshell.showtraceback)
        return [f"\x1b[1;31m{type(self).__name__}\x1b[0m: {self}"]


class ExerciseNotDone(_OneLine):
    """The exercise stub still raises NotImplementedError: write the function (the message says what)."""


class ExerciseWrong(_OneLine):
    """The learner's function disagrees with the reference; the message names the wrong term or shows got against
    expected."""


def fast_mode() -> bool:
    """True when the environment variable FAST is 1 (every budget shrunk: the test suite runs the notebooks so)."""
    return os.environ.get("FAST") == "1"


def solutions_enabled() -> bool:
    """True when GDDPG_SOLUTIONS=1: exercises use the reference solutions of :mod:`gddpg.course.solutions`."""
    return os.environ.get("GDDPG_SOLUTIONS") == "1"


def unfinished(name: str, message: str = "") -> ExerciseNotDone:
    """The one-line error of exercise ``name`` still being its stub: "finish exercise N first", and where to find a
    hint."""
    from gddpg.course.hints import HINTS

    number = HINTS[name].number if name in HINTS else "?"
    what = f" ({message})" if message else ""
    return ExerciseNotDone(
        f"finish exercise {number} first: '{name}' is still the stub{what}; course.hint('{name}') gives a hint"
    )


def attempt(fn: Callable, name: str) -> Callable:
    """The function a check should test: ``fn`` (the learner's), or with GDDPG_SOLUTIONS=1 the reference ``name``.

    The learner's function comes back wrapped: while it still raises the stub's NotImplementedError, any cell
    that calls it stops with :func:`unfinished`'s one line instead of a traceback.
    """
    if not solutions_enabled():
        if getattr(fn, "_gddpg_exercise", None) == name:
            return fn

        @functools.wraps(fn)
        def learners(*args: Any, **kwargs: Any) -> Any:
            try:
                result = fn(*args, **kwargs)
            except NotImplementedError as e:
                raise unfinished(name, str(e)) from None
            if inspect.isgenerator(result):  # a generator's stub raises on its first next(), not at the call
                return _guarded(result, name)
            return result

        learners._gddpg_exercise = name
        return learners
    from gddpg.course import solutions

    ref = getattr(solutions, name)
    print(
        f"GDDPG_SOLUTIONS=1: checking the reference solution of '{name}' instead of your "
        f"{getattr(fn, '__name__', 'function')}"
    )
    return ref


def _guarded(gen: Any, name: str) -> Any:
    try:
        first = next(gen)
    except NotImplementedError as e:
        raise unfinished(name, str(e)) from None
    except StopIteration as stop:
        return stop.value
    yield first
    return (yield from gen)


def expect(ok: Any, message: str, got: Any = None, expected: Any = None) -> None:
    """A check cell's own test: raise :class:`ExerciseWrong` with ``message`` (one line) unless ``ok``.

    Args:
        ok: the condition (anything truthy: a bool, a 0-d tensor).
        message: what is wrong when it fails, e.g. "differs from DDPG.update's target".
        got: optionally the learner's value, shown against ``expected`` in numbers.
        expected: the value it should equal.
    """
    if bool(ok):
        return
    if got is not None and expected is not None:
        from gddpg.course.checks.compare import got_vs_expected

        message = f"{message}: {got_vs_expected(got, expected)}"
    raise ExerciseWrong(message)


def hint(name: str, level: int = 1) -> None:
    """Print hint ``level`` (1: what the function must do, 2: how, 3: the formula) of exercise ``name``."""
    from gddpg.course.hints import HINTS

    if name not in HINTS:
        raise ValueError(f"hint: unknown exercise {name!r}; one of {', '.join(sorted(HINTS))}")
    entry = HINTS[name]
    if not isinstance(level, int) or not 1 <= level <= len(entry.levels):
        raise ValueError(f"hint: level must be an integer in [1, {len(entry.levels)}]; got {level!r}")
    more = (
        f"  (more: course.hint({name!r}, {level + 1}))"
        if level < len(entry.levels)
        else f"  (the solution: course.reveal({name!r}))"
    )
    print(f"exercise {entry.number} ({name}), hint {level}/{len(entry.levels)}: {entry.levels[level - 1]}{more}")


def reveal(name: str) -> str:
    """Print (and return) the source of the reference solution ``name`` in :mod:`gddpg.course.solutions`: try the hints
    first."""
    from gddpg.course import solutions
    from gddpg.course.hints import HINTS

    if name not in HINTS:
        raise ValueError(f"reveal: unknown exercise {name!r}; one of {', '.join(sorted(HINTS))}")
    source = inspect.getsource(getattr(solutions, name))
    print(source)
    return source


def repo_root(start: Path | None = None) -> Path:
    """The repository root (the folder holding pyproject.toml), from the notebook folder or the root itself."""
    here = Path.cwd() if start is None else Path(start)
    for p in (here, *here.parents):
        if (p / "pyproject.toml").is_file() and (p / "gddpg").is_dir():
            return p
    return Path(__file__).resolve().parents[2]


_STAMPING = {"on": False}


def stamp_figure(fig: Any) -> None:
    """Write the fast-mode warning across the middle of a matplotlib figure (once), translucent, clear of the axis
    labels."""
    if getattr(fig, "_gddpg_fast_stamp", False):
        return
    fig.text(
        0.5, 0.5, FAST_STAMP, ha="center", va="center", rotation=12, fontsize=13, color="crimson", alpha=0.35, zorder=10
    )
    fig._gddpg_fast_stamp = True


@contextlib.contextmanager
def unstamped() -> Iterator[None]:
    """Figures created inside are not stamped in fast mode: for figures of shipped results, which fast mode does not
    shrink."""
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
    print(
        "FAST mode: budgets shrunk, every figure below is stamped 'not a result'" if fast else "full mode: full budgets"
    )
    return fast


__all__ = [
    "FAST_STAMP",
    "ExerciseNotDone",
    "ExerciseWrong",
    "attempt",
    "expect",
    "fast_mode",
    "hint",
    "repo_root",
    "reveal",
    "setup",
    "solutions_enabled",
    "stamp_figure",
    "unfinished",
    "unstamped",
]
