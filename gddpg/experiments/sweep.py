"""Train a grid of algorithms x seeds in parallel processes (or on a Ray cluster).

``--algos`` entries are registered algorithms (``ddpg``, ``td3``, ``sac``,
``guided-ddpg``) or guided-DDPG variants (:data:`gddpg.guided.VARIANTS`),
each optionally followed by config overrides, e.g. ``guided-ddpg:c=100:n_ddpg=5``
(a tuple field such as ``hidden_sizes`` is written ``64x64``). The entry is
the run's label; its directory is the label with ``:`` written ``@``
(:func:`gddpg.experiments.runs.label_dirname`, so a results tree checks out on Windows)::

    OUT/sweep.json               the command lines, task, env, settings, machine, start time
    OUT/<label dir>/seed<k>/     progress.csv, checkpoint.pt, best.pt (what the Trainer writes)

``--preset NAME`` (:mod:`gddpg.presets`) puts a named setting beneath the
``--env`` options and every entry's overrides; sweep.json records it.
Rerunning the same command skips finished runs and resumes interrupted ones
from their checkpoints (exactly); a larger ``--rollouts`` extends every run.
Each run is one process with one torch thread; a failed run is reported in
the summary without stopping the others. Everything is checked before the
first run starts (every override as ``gddpg train`` checks it, the grid's
size against ``max_runs``, the output directory); the sweep holds the lock
on ``OUT`` and each run on its own directory (:mod:`gddpg.rundir`), so a
second sweep or a ``gddpg train`` on the same directory exits 2. In Python::

    from gddpg.experiments.sweep import plan, run_sweep
    from gddpg.experiments.runs import find_runs
    results = run_sweep(plan(["guided-ddpg", "ddpg"], [0, 1, 2], "lego-2x2", 600, "runs/table1"))
    plot_learning_curves(find_runs("runs/table1"))

This module plans the grid and runs it; the runs train in :mod:`~gddpg.experiments.sweep_executors` (local
processes or Ray), :mod:`~gddpg.experiments.sweep_manifest` writes ``sweep.json``, and
:mod:`~gddpg.experiments.sweep_monitor` shows their progress and sums up the results.
"""

from __future__ import annotations

import contextlib
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gddpg.algorithms import get_algorithm, resolve
from gddpg.experiments.runs import label_dirname
from gddpg.experiments.sweep_executors import RUN_FILES, require_ray, run_local, run_ray
from gddpg.experiments.sweep_manifest import write_manifest
from gddpg.experiments.sweep_monitor import Monitor, RunResult, is_complete, result_of
from gddpg.options import parse_field, parse_int
from gddpg.presets import DEFAULT_PRESET, get_preset
from gddpg.rl.config import TrainConfig, field_types

LABEL = re.compile(r"[A-Za-z0-9._=:-]+")
MAX_RUNS = 1000  # the grid size a sweep starts without --max-runs


@dataclass
class RunSpec:
    """One run of a sweep.

    Args:
        label: the ``--algos`` entry it came from (its directory under ``out``:
            :func:`gddpg.experiments.runs.label_dirname`).
        algo: the registered algorithm.
        overrides: config field -> value, applied to the algorithm's default config.
        task: gddpg task name or Gymnasium id.
        env_options: keyword arguments of ``gddpg.make_env``.
        train: the training loop's settings (rollouts, seed, evaluation, checkpoints).
        out: the sweep directory.
    """

    label: str
    algo: str
    overrides: dict[str, Any]
    task: str
    env_options: dict[str, Any]
    train: TrainConfig
    out: Path

    @property
    def seed(self) -> int:
        return self.train.seed

    @property
    def run_dir(self) -> Path:
        return self.out / label_dirname(self.label) / f"seed{self.seed}"


# ----- parsing ------------------------------------------------------------------
def parse_entry(entry: str) -> tuple[str, dict[str, Any]]:
    """``"guided-ddpg:c=10"`` -> ``("guided-ddpg", {"c": 10.0})``; a variant name brings its overrides.

    Args:
        entry: an algorithm or a variant (:func:`gddpg.algorithms.resolve`), then ``:key=value`` overrides (values in
            the grammar of :func:`gddpg.options.parse_field`; tuple fields as ``64x64``).

    Raises ValueError naming the allowed algorithms, variants or config fields.
    """
    if not LABEL.fullmatch(entry):
        raise ValueError(
            f"--algos entry {entry!r}: only letters, digits and . _ = : - are allowed (it names a directory)"
        )
    name, *items = entry.split(":")
    try:
        algo, overrides = resolve(name)
    except ValueError as e:
        raise ValueError(f"--algos entry {entry!r}: {e}") from None
    types = field_types(get_algorithm(algo).config_cls)
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--algos entry {entry!r}: override {item!r} must be key=value")
        if key not in types:
            raise ValueError(
                f"--algos entry {entry!r}: {algo} has no config field {key!r}; its fields are "
                f"{', '.join(sorted(types))}"
            )
        try:
            overrides[key] = parse_field(types[key], text)
        except ValueError as e:
            raise ValueError(
                f"--algos entry {entry!r}: {key} must be a {_type_name(types[key])}; got {text!r} ({e})"
            ) from None
    try:  # the checks `gddpg train` makes of the same values, before any run starts
        get_algorithm(algo).config_cls().replace(**overrides)
    except ValueError as e:
        raise ValueError(f"--algos entry {entry!r}: {e}") from None
    return algo, overrides


def _type_name(tp: Any) -> str:
    text = getattr(tp, "__name__", None) or str(tp)
    return (
        "tuple of integers (like 64x64)" if text == "tuple" else text.replace("typing.", "").replace("NoneType", "none")
    )


def seed_ranges(text: str) -> list[range]:
    """The ranges ``--seeds`` lists, checked but not expanded (``0-100000000`` is two numbers here, not 10^8 seeds).

    Args:
        text: the ``--seeds`` value (see :func:`parse_seeds`).
    """
    ranges = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        try:
            a, b = parse_int(lo), parse_int(hi if dash else lo)
        except ValueError:
            raise ValueError(f"--seeds must be non-negative integers like 0-4, 0,2,5 or 3; got {text!r}") from None
        if a < 0 or b >= 2**32:
            raise ValueError(f"--seeds must lie in [0, 4294967295]; got {text!r}")
        if a > b:
            raise ValueError(f"--seeds range {part!r} is empty (write low-high)")
        ranges.append(range(a, b + 1))
    return ranges


def check_grid(n_entries: int, n_seeds: int, max_runs: int = MAX_RUNS) -> int:
    """The number of runs of ``n_entries`` x ``n_seeds``; ValueError saying how many when it is more than ``max_runs``.

    Args:
        n_entries: ``--algos`` entries.
        n_seeds: seeds.
        max_runs: the most runs to start (``--max-runs``).
    """
    n = n_entries * n_seeds
    if n > max_runs:
        raise ValueError(
            f"the grid would start {n} runs ({n_entries} --algos entries x {n_seeds} seeds), more than "
            f"--max-runs {max_runs}: give fewer seeds or entries, or a larger --max-runs"
        )
    return n


def parse_seeds(text: str, max_seeds: int = MAX_RUNS) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,2,5"`` -> [0, 2, 5]; ``"3"`` -> [3] (ranges and lists mix: ``0-2,7``).

    Args:
        text: the ``--seeds`` value; non-negative integers, each at most once.
        max_seeds: ValueError (before expanding the ranges) when they hold more seeds than this.
    """
    ranges = seed_ranges(text)
    check_grid(1, sum(map(len, ranges)), max_seeds)
    seeds = [s for r in ranges for s in r]
    if len(set(seeds)) < len(seeds):
        raise ValueError(f"--seeds lists a seed twice: {text!r}")
    return seeds


def plan(
    algos: list[str],
    seeds: list[int],
    task: str,
    rollouts: int,
    out: str | os.PathLike,
    env_options: dict[str, Any] | None = None,
    eval_every: int = 20,
    eval_episodes: int = 10,
    checkpoint_every: int = 25,
    preset: str = DEFAULT_PRESET,
) -> list[RunSpec]:
    """The runs of the grid ``algos`` x ``seeds``, seed-major.

    Args:
        algos: ``--algos`` entries (see :func:`parse_entry`), each at most once.
        seeds: run seeds.
        task: gddpg task name or Gymnasium id.
        rollouts: rollout budget of every run, >= 1.
        out: the sweep directory.
        env_options: keyword arguments of ``gddpg.make_env`` for every run (checked here by making each run's env
            once). A run's env also takes the preset's options for its algorithm
            (:attr:`gddpg.presets.Preset.env_overrides`), which sweep.json's ``env_options`` leave out and its
            ``preset`` names.
        eval_every: deterministic evaluation every this many rollouts.
        eval_episodes: episodes per evaluation.
        checkpoint_every: checkpoint every this many rollouts (interrupted runs resume from the last one).
        preset: a named setting of :mod:`gddpg.presets`: its env options beneath ``env_options``, its config
            overrides beneath each entry's (recorded in sweep.json and in every run's checkpoint).

    Every value is checked here, before any run starts (ValueError naming it): the overrides as ``gddpg train`` checks
    them, the env options by making the env once, and ``out``, which must not be a file or a run directory of
    ``gddpg train``.
    """
    from gddpg import make_env

    check_sweep_out(out)
    if not algos or not seeds:
        raise ValueError("a sweep needs at least one --algos entry and one seed")
    if len(set(algos)) < len(algos):
        raise ValueError(f"--algos lists an entry twice: {','.join(algos)}")
    if not isinstance(rollouts, int) or rollouts < 1:
        raise ValueError(f"--rollouts must be an integer >= 1; got {rollouts!r}")
    chosen = get_preset(preset)
    given_env, env_options = env_options, chosen.env(env_options)
    parsed, checked = [], []
    for entry in algos:
        algo, own = parse_entry(entry)
        overrides = {**chosen.config_overrides(algo), **own}  # the entry's over the preset's
        try:
            get_algorithm(algo).config_cls().replace(**overrides)
        except ValueError as e:
            raise ValueError(f"--algos entry {entry!r} with --preset {preset}: {e}") from None
        parsed.append((entry, algo, overrides))
        run_env = chosen.env(given_env, algo)  # with the preset's options for this algorithm, if it has any
        if run_env not in checked:
            checked.append(run_env)
            try:
                make_env(task, **run_env).close()  # a bad task or env option fails now, not in every run
            except TypeError as e:  # an option the env does not take
                raise ValueError(f"--env {run_env}: {e}") from None
    specs = []
    for seed in seeds:  # seed-major: a sweep cut short has every algorithm on its first seeds
        for entry, algo, overrides in parsed:
            train = TrainConfig(
                rollouts=rollouts,
                seed=seed,
                eval_every=eval_every,
                eval_episodes=eval_episodes,
                checkpoint_every=checkpoint_every,
                progress=False,
                threads=1,
                preset=preset,
            )
            train.validate()
            specs.append(RunSpec(entry, algo, overrides, task, env_options, train, Path(out)))
    return specs


def check_sweep_out(out: str | os.PathLike) -> Path:
    """``out`` as a Path if it can be a sweep directory (new, or a sweep's); ValueError for an empty name, a file, or a
    ``gddpg train`` run directory."""
    if not str(out).strip():
        raise ValueError("--out must name a directory; got an empty string (an unset shell variable?)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a directory (new, or a sweep's); {str(out)!r} is a file")
    found = [f for f in RUN_FILES if (out / f).exists()]
    if found and not (out / "sweep.json").exists():
        raise ValueError(
            f"--out {str(out)!r} holds a run of `gddpg train` ({', '.join(found)}), not a sweep: give a "
            "new directory (a sweep writes OUT/<entry>/seed<k>/ and OUT/sweep.json)"
        )
    return out


# ----- the sweep ---------------------------------------------------------------
def run_sweep(
    specs: list[RunSpec],
    workers: int | None = None,
    ray_address: str | None = None,
    report_every: float = 60.0,
    command: str | None = None,
) -> list[RunResult]:
    """Train every run of ``specs`` not yet complete, in parallel; returns one result per spec, in order.

    Args:
        specs: runs from :func:`plan` (their sweep.json is written first, see
            :func:`~gddpg.experiments.sweep_manifest.write_manifest`).
        workers: parallel processes (default ``os.cpu_count()``), at most the number of runs to train.
        ray_address: None for local processes; else one Ray task per run: ``"local"`` starts Ray on this machine,
            ``"auto"`` or ``"ray://host:10001"`` joins a cluster (where gddpg must be installed).
        report_every: seconds between progress lines when stdout is not a terminal.
        command: command line recorded in sweep.json (default ``sys.argv``).

    Ctrl-C stops the runs (each saves a checkpoint) and returns, with those runs ``interrupted``; a rerun resumes them.
    A run that raises is ``failed``, with its error; the others go on.
    """
    from gddpg.rundir import hold

    if ray_address:
        require_ray()  # fail before writing anything
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise ValueError(f"--workers must be an integer >= 1 (parallel processes); got {workers!r}")
    with contextlib.ExitStack() as locks:
        for out in dict.fromkeys(s.out for s in specs):
            check_sweep_out(out)
            locks.enter_context(hold(out, "--out"))  # one sweep per directory
        return _run_sweep(specs, workers, ray_address, report_every, command)


def _run_sweep(
    specs: list[RunSpec], workers: int | None, ray_address: str | None, report_every: float, command: str | None
) -> list[RunResult]:
    for out in dict.fromkeys(s.out for s in specs):
        write_manifest([s for s in specs if s.out == out], command)
    results = [RunResult(s, "not started") for s in specs]
    todo = []
    for i, s in enumerate(specs):
        if is_complete(s):
            results[i] = result_of(s, "skipped")
        else:
            todo.append(i)
    monitor = Monitor(specs, report_every)

    def finish(i: int, status: str, error: str | None) -> None:
        results[i] = result_of(specs[i], status, error)
        monitor.finish(i, results[i])

    for i, r in enumerate(results):
        if r.status == "skipped":
            monitor.finish(i, r)
    try:
        if todo and ray_address:
            run_ray(specs, todo, ray_address, finish, monitor.tick)
        elif todo:
            run_local(specs, todo, max(1, min(workers or os.cpu_count() or 1, len(todo))), finish, monitor.tick)
    finally:
        monitor.close()
    return results


__all__ = [
    "MAX_RUNS",
    "RunResult",
    "RunSpec",
    "check_grid",
    "check_sweep_out",
    "parse_entry",
    "parse_seeds",
    "plan",
    "run_sweep",
    "seed_ranges",
]
