"""Train a grid of algorithms x seeds in parallel processes (or on a Ray cluster).

``--algos`` entries are registered algorithms (``ddpg``, ``td3``, ``sac``,
``guided-ddpg``) or guided-DDPG variants (:data:`gddpg.guided.VARIANTS`),
each optionally followed by config overrides, e.g. ``guided-ddpg:c=100:n_ddpg=5``
(a tuple field such as ``hidden_sizes`` is written ``64x64``). The entry is
the run's label; its directory is the label with ``:`` written ``@``
(:func:`gddpg.experiments.analysis.label_dirname`, so a results tree checks out on Windows)::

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
    from gddpg.experiments.analysis import find_runs
    results = run_sweep(plan(["guided-ddpg", "ddpg"], [0, 1, 2], "lego-2x2", 600, "runs/table1"))
    plot_learning_curves(find_runs("runs/table1"))
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import glob
import json
import multiprocessing as mp
import os
import platform
import re
import signal
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from gddpg.algorithms import get_algorithm, resolve
from gddpg.experiments.analysis import label_dirname
from gddpg.options import parse_field, parse_int
from gddpg.presets import DEFAULT_PRESET, get_preset
from gddpg.rl.config import TrainConfig, field_types

RUN_FILES = ("progress.csv", "checkpoint.pt", "best.pt")
LABEL = re.compile(r"[A-Za-z0-9._=:-]+")
POLL_S = 2.0  # how often the parent reads the runs' progress.csv
MAX_RUNS = 1000  # the grid size a sweep starts without --max-runs


@dataclass
class RunSpec:
    """One run of a sweep.

    Args:
        label: the ``--algos`` entry it came from (its directory under ``out``: :func:`gddpg.experiments.analysis.label_dirname`).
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


@dataclass
class RunResult:
    """What became of one run.

    Args:
        spec: the run.
        status: ``done``, ``skipped`` (already complete), ``failed``, ``interrupted`` or ``not started``.
        rollouts: rollouts in its progress.csv.
        best_eval: best evaluation success rate logged (None: no evaluation yet, or the env reports no success).
        last_eval: the last one.
        wall_time: the run's training time in s (all its sessions together, from progress.csv).
        error: the exception of a failed run, as ``Type: message``.
    """

    spec: RunSpec
    status: str
    rollouts: int = 0
    best_eval: float | None = None
    last_eval: float | None = None
    wall_time: float = 0.0
    error: str | None = None


# ----- parsing ------------------------------------------------------------------
def parse_entry(entry: str) -> tuple[str, dict[str, Any]]:
    """``"guided-ddpg:c=10"`` -> ``("guided-ddpg", {"c": 10.0})``; a variant name brings its overrides.

    Args:
        entry: an algorithm or a variant (:func:`gddpg.algorithms.resolve`), then ``:key=value`` overrides (values in
            the grammar of :func:`gddpg.options.parse_field`; tuple fields as ``64x64``).

    Raises ValueError naming the allowed algorithms, variants or config fields.
    """
    if not LABEL.fullmatch(entry):
        raise ValueError(f"--algos entry {entry!r}: only letters, digits and . _ = : - are allowed (it names a directory)")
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
            raise ValueError(f"--algos entry {entry!r}: {algo} has no config field {key!r}; its fields are {', '.join(sorted(types))}")
        try:
            overrides[key] = parse_field(types[key], text)
        except ValueError as e:
            raise ValueError(f"--algos entry {entry!r}: {key} must be a {_type_name(types[key])}; got {text!r} ({e})") from None
    try:  # the checks `gddpg train` makes of the same values, before any run starts
        get_algorithm(algo).config_cls().replace(**overrides)
    except ValueError as e:
        raise ValueError(f"--algos entry {entry!r}: {e}") from None
    return algo, overrides


def _type_name(tp: Any) -> str:
    text = getattr(tp, "__name__", None) or str(tp)
    return "tuple of integers (like 64x64)" if text == "tuple" else text.replace("typing.", "").replace("NoneType", "none")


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
        raise ValueError(f"the grid would start {n} runs ({n_entries} --algos entries x {n_seeds} seeds), more than --max-runs {max_runs}: give fewer seeds or entries, or a larger --max-runs")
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
        env_options: keyword arguments of ``gddpg.make_env`` for every run (checked here by making the env once).
        eval_every: deterministic evaluation every this many rollouts.
        eval_episodes: episodes per evaluation.
        checkpoint_every: checkpoint every this many rollouts (interrupted runs resume from the last one).
        preset: a named setting of :mod:`gddpg.presets`: its env options beneath ``env_options``, its config
            overrides beneath each entry's (recorded in sweep.json and in every run's checkpoint).

    Every value is checked here, before any run starts (ValueError naming it): the overrides as ``gddpg train`` checks
    them, the env options by making the env once, and ``out``, which must not be a file or a run directory of ``gddpg train``.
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
    env_options = chosen.env(env_options)
    try:
        make_env(task, **env_options).close()  # a bad task or env option fails now, not in every run
    except TypeError as e:  # an option the env does not take
        raise ValueError(f"--env {env_options}: {e}") from None
    parsed = []
    for entry in algos:
        algo, own = parse_entry(entry)
        overrides = {**chosen.config_overrides(algo), **own}  # the entry's over the preset's
        try:
            get_algorithm(algo).config_cls().replace(**overrides)
        except ValueError as e:
            raise ValueError(f"--algos entry {entry!r} with --preset {preset}: {e}") from None
        parsed.append((entry, algo, overrides))
    specs = []
    for seed in seeds:  # seed-major: a sweep cut short has every algorithm on its first seeds
        for entry, algo, overrides in parsed:
            train = TrainConfig(rollouts=rollouts, seed=seed, eval_every=eval_every, eval_episodes=eval_episodes, checkpoint_every=checkpoint_every, progress=False, threads=1, preset=preset)
            train.validate()
            specs.append(RunSpec(entry, algo, overrides, task, env_options, train, Path(out)))
    return specs


def check_sweep_out(out: str | os.PathLike) -> Path:
    """``out`` as a Path if it can be a sweep directory (new, or a sweep's); ValueError for an empty name, a file, or a ``gddpg train`` run directory."""
    if not str(out).strip():
        raise ValueError("--out must name a directory; got an empty string (an unset shell variable?)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a directory (new, or a sweep's); {str(out)!r} is a file")
    found = [f for f in RUN_FILES if (out / f).exists()]
    if found and not (out / "sweep.json").exists():
        raise ValueError(f"--out {str(out)!r} holds a run of `gddpg train` ({', '.join(found)}), not a sweep: give a new directory (a sweep writes OUT/<entry>/seed<k>/ and OUT/sweep.json)")
    return out


def _progress(run_dir: Path) -> tuple[int, list[float], float]:
    """(rollouts, evaluation success rates, wall time) of a run's progress.csv; zeros when there is none yet."""
    try:
        with open(run_dir / "progress.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        evals = [float(r["eval_success"]) for r in rows if r.get("eval_success")]
        return (int(rows[-1]["rollout"]), evals, float(rows[-1]["wall_time"])) if rows else (0, evals, 0.0)
    except (OSError, ValueError, KeyError, TypeError):  # missing, or a row half written right now
        return 0, [], 0.0


def _result(spec: RunSpec, status: str, error: str | None = None) -> RunResult:
    n, evals, wall = _progress(spec.run_dir)
    return RunResult(spec, status, n, max(evals, default=None), evals[-1] if evals else None, wall, error)


def _complete(spec: RunSpec) -> bool:
    return (spec.run_dir / "checkpoint.pt").exists() and _progress(spec.run_dir)[0] >= spec.train.rollouts


def write_manifest(specs: list[RunSpec], command: str | None = None) -> dict[str, Any]:
    """Write ``OUT/sweep.json`` for runs sharing one ``out``; refuse to mix settings with an earlier sweep there.

    Args:
        specs: the runs (all with the same ``out``, task, env options and loop settings).
        command: the command line to record (default: ``sys.argv`` joined).

    Raises ValueError if sweep.json records another task, preset, env options, evaluation settings or a larger
    rollout budget (a larger one here extends the runs). Labels and seeds accumulate over invocations.
    """
    import torch

    s = specs[0]
    path = s.out / "sweep.json"
    new = {
        "command": _command_line() if command is None else command,
        "task": s.task,
        "preset": s.train.preset,
        "env_options": json.loads(json.dumps(s.env_options)),
        "algos": list(dict.fromkeys(r.label for r in specs)),
        "seeds": sorted({r.seed for r in specs}),
        "rollouts": s.train.rollouts,
        "eval_every": s.train.eval_every,
        "eval_episodes": s.train.eval_episodes,
        "checkpoint_every": s.train.checkpoint_every,
        "cpu_count": os.cpu_count(),
        "platform": f"{platform.platform()} {platform.machine()}",
        **cpu_numerics(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if path.exists():
        old = json.loads(path.read_text())
        old.setdefault("preset", DEFAULT_PRESET)  # a sweep.json without one ran on the defaults
        differ = [k for k in ("task", "preset", "env_options", "eval_every", "eval_episodes") if old.get(k) != new[k]]
        if differ or new["rollouts"] < old["rollouts"]:
            what = ", ".join(f"{k} {old.get(k)!r}" for k in differ + (["rollouts"] if new["rollouts"] < old["rollouts"] else []))
            raise ValueError(f"{path} records another sweep ({what}); use another --out, or the same settings (a larger --rollouts extends the runs)")
        new["algos"] = list(dict.fromkeys(old["algos"] + new["algos"]))
        new["commands"] = list(dict.fromkeys(old.get("commands", [old["command"]]) + [new["command"]]))  # every invocation that added to it
        new["started"] = old.get("started", new["started"])
        new["seeds"] = sorted(set(old["seeds"]) | set(new["seeds"]))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(new, indent=2) + "\n")
    return new


def cpu_numerics() -> dict[str, str | None]:
    """The machine's CPU model (``cpu``) and the OpenBLAS kernel NumPy runs on it (``blas_core``), None where unknown.

    A seeded run is bit-identical only on the same kernels: OpenBLAS picks its
    kernel for the CPU at load time, and the supervisor's linear algebra rounds
    differently on another one (the guide, "Reproducing the paper's experiments", Reproducibility). Recorded in
    ``sweep.json`` for the machine that ran the sweep command (a Ray worker may differ).
    """
    import numpy as np

    cpu = platform.processor() or None
    with contextlib.suppress(OSError):
        cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")), cpu)
    core = None
    libs = glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "*openblas*"))  # a NumPy wheel's own OpenBLAS
    if libs:
        lib = ctypes.CDLL(libs[0])
        names = ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename64_", "openblas_get_corename")
        getter = next((getattr(lib, n) for n in names if hasattr(lib, n)), None)
        if getter is not None:
            getter.restype = ctypes.c_char_p
            core = getter().decode()
    return {"cpu": cpu, "blas_core": core}


def _command_line() -> str:
    """``sys.argv`` as the user would type it (``python -m gddpg ...`` rather than the path of ``__main__.py``)."""
    argv = list(sys.argv)
    if argv and argv[0].endswith("__main__.py"):
        argv[0] = "python -m gddpg"
    return " ".join(argv)


# ----- one run, wherever it executes ----------------------------------------------
def train_run(spec: RunSpec, directory: Path) -> None:
    """Train ``spec`` in ``directory``: resume from its checkpoint.pt if there is one (exactly), else start fresh.

    Args:
        spec: the run.
        directory: where progress.csv and the checkpoints are (``spec.run_dir``, or a Ray worker's temporary dir).
    """
    from gddpg.algorithms import start_or_resume
    from gddpg.rundir import hold

    with hold(directory, "run directory"):  # one writer: a `gddpg train --resume` there meanwhile is refused, and refuses this
        start_or_resume(spec.algo, spec.task, spec.overrides, spec.train, spec.env_options, directory).train()


def _attempt(spec: RunSpec, directory: Path) -> tuple[str, str | None]:
    """(status, error) of :func:`train_run`; the traceback of a failure goes to stderr."""
    try:
        train_run(spec, directory)
        return "done", None
    except KeyboardInterrupt:  # the Trainer has saved a checkpoint
        return "interrupted", None
    except ValueError as e:  # what the run found wrong with its directory (a damaged log, another writer): its message says it
        return "failed", str(e)
    except Exception as e:
        traceback.print_exc()
        return "failed", f"{type(e).__name__}: {e}"


def interrupt_handler(signum: int, frame: Any) -> None:
    """A signal handler that raises KeyboardInterrupt (SIGTERM stops a sweep and its workers as Ctrl-C does)."""
    raise KeyboardInterrupt


def _worker(conn: Any) -> None:
    """A worker process: trains the runs the parent sends, one after the other, until it sends None."""
    # The terminal's Ctrl-C reaches every process; the parent forwards it once, as SIGTERM, so that a second
    # Ctrl-C cannot cut short the checkpoint the Trainer writes on the first.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, interrupt_handler)
    with contextlib.suppress(KeyboardInterrupt, EOFError):  # interrupted while idle, or the parent is gone
        while (spec := conn.recv()) is not None:
            conn.send(_attempt(spec, spec.run_dir))


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Children read these when numpy loads (before any code of ours runs): one BLAS thread per run, unless set."""
    names = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    unset = [n for n in names if n not in os.environ]
    os.environ.update(dict.fromkeys(unset, "1"))
    try:
        yield
    finally:
        for n in unset:
            os.environ.pop(n, None)


def _run_local(specs: list[RunSpec], todo: list[int], workers: int, finish: Callable[[int, str, str | None], None], tick: Callable[[], None]) -> None:
    """The runs on at most ``workers`` spawned processes (torch is not fork-safe), each reused run after run."""
    ctx = mp.get_context("spawn")
    queue, pool, busy = list(todo), [], {}  # pool: (process, its pipe); busy: pipe -> (process, run index)
    try:
        while queue or busy:
            idle = [w for w in pool if w[1] not in busy]
            while queue and (idle or len(pool) < workers):
                if not idle:
                    conn, child = ctx.Pipe()
                    p = ctx.Process(target=_worker, args=(child,), daemon=True)
                    with _one_blas_thread():
                        p.start()
                    child.close()  # the worker's end: its exit makes conn readable (EOF) even if it sent nothing
                    pool.append((p, conn))
                    idle.append((p, conn))
                p, conn = idle.pop()
                conn.send(specs[queue[0]])
                busy[conn] = (p, queue.pop(0))
            for conn in wait(list(busy), timeout=POLL_S):
                p, i = busy.pop(conn)
                got = _receive(conn)
                if got is None:  # the worker died: killed, out of memory, a crash in native code
                    pool.remove((p, conn))
                    p.join()
                    got = ("failed", f"the worker process exited with code {p.exitcode}")
                finish(i, *got)
            tick()
    except KeyboardInterrupt:
        for p, _ in busy.values():
            os.kill(p.pid, signal.SIGTERM)
        for conn, (_, i) in busy.items():
            finish(i, *(_receive(conn) or ("interrupted", None)))
    finally:
        for _, conn in pool:
            with contextlib.suppress(OSError):
                conn.send(None)
        for p, _ in pool:
            p.join()


def _receive(conn: Any) -> tuple[str, str | None] | None:
    """What a worker sent back, or None if it exited without a word."""
    try:
        return conn.recv()
    except (EOFError, OSError):
        return None


def _ray():
    try:
        import ray
    except ImportError:
        raise ImportError("--ray needs Ray: pip install 'gddpg[ray]' (or pip install ray)") from None
    return ray


def _ray_task(spec: RunSpec, files: dict[str, bytes]) -> tuple[str, str | None, dict[str, bytes]]:
    """A run on a Ray worker, which may not see the driver's disk: it trains in a temporary dir and returns its files."""
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name, data in files.items():
            (d / name).write_bytes(data)
        status, error = _attempt(spec, d)
        return status, error, {n: (d / n).read_bytes() for n in RUN_FILES if (d / n).exists()}


def _run_ray(specs: list[RunSpec], todo: list[int], address: str, finish: Callable[[int, str, str | None], None], tick: Callable[[], None]) -> None:
    """One Ray task (one CPU) per run. Progress shows as runs come back: the files live on the workers until then."""
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=None if address == "local" else address)
    task = ray.remote(num_cpus=1)(_ray_task)
    refs = {}
    for i in todo:  # an interrupted run resumes from the checkpoint the driver holds
        d = specs[i].run_dir
        files = {n: (d / n).read_bytes() for n in RUN_FILES if (d / n).exists()} if (d / "checkpoint.pt").exists() else {}
        refs[task.remote(specs[i], files)] = i
    try:
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1, timeout=POLL_S)
            for ref in done:
                i = refs.pop(ref)
                try:
                    status, error, files = ray.get(ref)
                except Exception as e:  # the worker died, or the task could not be deserialized there
                    status, error, files = "failed", f"{type(e).__name__}: {e}", {}
                specs[i].run_dir.mkdir(parents=True, exist_ok=True)
                for name, data in files.items():
                    tmp = specs[i].run_dir / f"{name}.tmp"
                    tmp.write_bytes(data)
                    os.replace(tmp, specs[i].run_dir / name)
                finish(i, status, error)
            tick()
    except KeyboardInterrupt:
        for ref, i in refs.items():
            ray.cancel(ref)
            finish(i, "interrupted", "Ray runs restart from the last checkpoint that came back")
    finally:
        if started:
            ray.shutdown()


# ----- the sweep ---------------------------------------------------------------
class _Monitor:
    """One tqdm bar per run on a terminal; otherwise a line per unfinished run every ``report_every`` s and one as each ends."""

    def __init__(self, specs: list[RunSpec], report_every: float):
        from tqdm.auto import tqdm

        self.specs, self.report_every, self.last = specs, report_every, time.monotonic()
        self.done: dict[int, RunResult] = {}
        self.bars = [tqdm(total=s.train.rollouts, desc=f"{s.label} s{s.seed}", position=i, unit="rollout", leave=True, file=sys.stdout) for i, s in enumerate(specs)] if sys.stdout.isatty() else None

    def tick(self) -> None:
        report = self.bars is None and time.monotonic() - self.last >= self.report_every
        for i, s in enumerate(self.specs):
            if i in self.done or not (self.bars or report):
                continue
            n, evals, _ = _progress(s.run_dir)
            ev = f"eval success {evals[-1]:.2f}" if evals else "no eval yet"
            if self.bars:
                self.bars[i].n = n
                self.bars[i].set_postfix_str(ev)  # refreshes
            else:
                print(f"[{time.strftime('%H:%M:%S')}] {s.label} s{s.seed}: {n}/{s.train.rollouts} rollouts, {ev}", flush=True)
        if report:
            self.last = time.monotonic()

    def finish(self, i: int, r: RunResult) -> None:
        self.done[i] = r
        shown = f"{r.status}, {r.rollouts} rollouts" + (f", eval success {r.last_eval:.2f}" if r.last_eval is not None else "") + (f": {r.error}" if r.error else "")
        if self.bars:
            self.bars[i].n = r.rollouts
            self.bars[i].set_postfix_str(shown)
        else:
            print(f"[{time.strftime('%H:%M:%S')}] {r.spec.label} s{r.spec.seed}: {shown}", flush=True)

    def close(self) -> None:
        for bar in self.bars or []:
            bar.close()


def run_sweep(specs: list[RunSpec], workers: int | None = None, ray_address: str | None = None, report_every: float = 60.0, command: str | None = None) -> list[RunResult]:
    """Train every run of ``specs`` not yet complete, in parallel; returns one result per spec, in order.

    Args:
        specs: runs from :func:`plan` (their sweep.json is written first, see :func:`write_manifest`).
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
        _ray()  # fail before writing anything
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise ValueError(f"--workers must be an integer >= 1 (parallel processes); got {workers!r}")
    with contextlib.ExitStack() as locks:
        for out in dict.fromkeys(s.out for s in specs):
            check_sweep_out(out)
            locks.enter_context(hold(out, "--out"))  # one sweep per directory
        return _run_sweep(specs, workers, ray_address, report_every, command)


def _run_sweep(specs: list[RunSpec], workers: int | None, ray_address: str | None, report_every: float, command: str | None) -> list[RunResult]:
    for out in dict.fromkeys(s.out for s in specs):
        write_manifest([s for s in specs if s.out == out], command)
    results = [RunResult(s, "not started") for s in specs]
    todo = []
    for i, s in enumerate(specs):
        if _complete(s):
            results[i] = _result(s, "skipped")
        else:
            todo.append(i)
    monitor = _Monitor(specs, report_every)

    def finish(i: int, status: str, error: str | None) -> None:
        results[i] = _result(specs[i], status, error)
        monitor.finish(i, results[i])

    for i, r in enumerate(results):
        if r.status == "skipped":
            monitor.finish(i, r)
    try:
        if todo and ray_address:
            _run_ray(specs, todo, ray_address, finish, monitor.tick)
        elif todo:
            _run_local(specs, todo, max(1, min(workers or os.cpu_count() or 1, len(todo))), finish, monitor.tick)
    finally:
        monitor.close()
    return results


def format_summary(results: list[RunResult]) -> str:
    """A table of the results: run, seed, status, rollouts, best and last evaluation success, wall time, error.

    Args:
        results: from :func:`run_sweep`.
    """
    w = max([len(r.spec.label) for r in results] + [3])
    show = lambda v: "-" if v is None else f"{v:.2f}"
    lines = [f"{'run':{w}s} {'seed':>4s} {'status':11s} {'rollouts':>8s} {'best eval':>9s} {'last eval':>9s} {'wall min':>8s}"]
    for r in results:
        line = f"{r.spec.label:{w}s} {r.spec.seed:4d} {r.status:11s} {r.rollouts:8d} {show(r.best_eval):>9s} {show(r.last_eval):>9s} {r.wall_time / 60:8.1f}"
        lines.append(line + (f"  {r.error}" if r.error else ""))
    return "\n".join(lines)


__all__ = ["RunResult", "RunSpec", "format_summary", "parse_entry", "parse_seeds", "plan", "run_sweep", "train_run", "write_manifest"]
