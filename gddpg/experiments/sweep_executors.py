"""Where a sweep's runs train: spawned local processes, one run after another on each, or one Ray task per run."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import tempfile
import traceback
from collections.abc import Callable, Iterator
from multiprocessing.connection import wait
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gddpg.experiments.sweep import RunSpec

RUN_FILES = ("progress.csv", "checkpoint.pt", "best.pt")  # what a run writes, and a Ray worker sends back
POLL_S = 2.0  # how often the parent reads the runs' progress.csv


def train_run(spec: RunSpec, directory: Path) -> None:
    """Train ``spec`` in ``directory``: resume from its checkpoint.pt if there is one (exactly), else start fresh.

    Args:
        spec: the run.
        directory: where progress.csv and the checkpoints are (``spec.run_dir``, or a Ray worker's temporary dir).
    """
    from gddpg.algorithms import start_or_resume
    from gddpg.rundir import hold

    with hold(
        directory, "run directory"
    ):  # one writer: a `gddpg train --resume` there meanwhile is refused, and refuses this
        start_or_resume(spec.algo, spec.task, spec.overrides, spec.train, spec.env_options, directory).train()


def attempt(spec: RunSpec, directory: Path) -> tuple[str, str | None]:
    """(status, error) of :func:`train_run`; the traceback of a failure goes to stderr.

    Args:
        spec: the run.
        directory: where it trains.
    """
    try:
        train_run(spec, directory)
        return "done", None
    except KeyboardInterrupt:  # the Trainer has saved a checkpoint
        return "interrupted", None
    except (
        ValueError
    ) as e:  # what the run found wrong with its directory (a damaged log, another writer): its message says it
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
            conn.send(attempt(spec, spec.run_dir))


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


def run_local(
    specs: list[RunSpec],
    todo: list[int],
    workers: int,
    finish: Callable[[int, str, str | None], None],
    tick: Callable[[], None],
) -> None:
    """The runs on at most ``workers`` spawned processes (torch is not fork-safe), each reused run after run.

    Args:
        specs: the sweep's runs.
        todo: the indices in ``specs`` of those to train.
        workers: the most processes at once.
        finish: called with (index, status, error) as each run ends.
        tick: called every :data:`POLL_S` s or sooner (the progress display).
    """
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


def require_ray():
    """The ``ray`` module; ImportError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ImportError("--ray needs Ray: pip install 'gddpg[ray]' (or pip install ray)") from None
    return ray


def _ray_task(spec: RunSpec, files: dict[str, bytes]) -> tuple[str, str | None, dict[str, bytes]]:
    """A run on a Ray worker, which may not see the driver's disk: it trains in a temporary dir and returns its
    files."""
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name, data in files.items():
            (d / name).write_bytes(data)
        status, error = attempt(spec, d)
        return status, error, {n: (d / n).read_bytes() for n in RUN_FILES if (d / n).exists()}


def run_ray(
    specs: list[RunSpec],
    todo: list[int],
    address: str,
    finish: Callable[[int, str, str | None], None],
    tick: Callable[[], None],
) -> None:
    """One Ray task (one CPU) per run. Progress shows as runs come back: the files live on the workers until then.

    Args:
        specs: the sweep's runs.
        todo: the indices in ``specs`` of those to train.
        address: ``"local"`` starts Ray here; else the address of a cluster (``"auto"``, ``"ray://host:10001"``).
        finish: called with (index, status, error) as each run comes back.
        tick: called every :data:`POLL_S` s or sooner (the progress display).
    """
    ray = require_ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=None if address == "local" else address)
    task = ray.remote(num_cpus=1)(_ray_task)
    refs = {}
    for i in todo:  # an interrupted run resumes from the checkpoint the driver holds
        d = specs[i].run_dir
        files = (
            {n: (d / n).read_bytes() for n in RUN_FILES if (d / n).exists()} if (d / "checkpoint.pt").exists() else {}
        )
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


__all__ = ["POLL_S", "RUN_FILES", "attempt", "interrupt_handler", "require_ray", "run_local", "run_ray", "train_run"]
