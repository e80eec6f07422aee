"""What became of a sweep's runs: their results from progress.csv, the live progress display, the summary table."""

from __future__ import annotations

import csv
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gddpg.experiments.sweep import RunSpec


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


def read_progress(run_dir: Path) -> tuple[int, list[float], float]:
    """(rollouts, evaluation success rates, wall time) of a run's progress.csv; zeros when there is none yet.

    Args:
        run_dir: the run's directory.
    """
    try:
        with open(run_dir / "progress.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        evals = [float(r["eval_success"]) for r in rows if r.get("eval_success")]
        return (int(rows[-1]["rollout"]), evals, float(rows[-1]["wall_time"])) if rows else (0, evals, 0.0)
    except (OSError, ValueError, KeyError, TypeError):  # missing, or a row half written right now
        return 0, [], 0.0


def result_of(spec: RunSpec, status: str, error: str | None = None) -> RunResult:
    """``spec``'s result with ``status``: what its progress.csv holds now (rollouts, evaluations, wall time).

    Args:
        spec: the run.
        status: what became of it (see :class:`RunResult`).
        error: the exception of a failed run.
    """
    n, evals, wall = read_progress(spec.run_dir)
    return RunResult(spec, status, n, max(evals, default=None), evals[-1] if evals else None, wall, error)


def is_complete(spec: RunSpec) -> bool:
    """Whether ``spec`` has a checkpoint and has logged its whole rollout budget.

    Args:
        spec: the run.
    """
    return (spec.run_dir / "checkpoint.pt").exists() and read_progress(spec.run_dir)[0] >= spec.train.rollouts


class Monitor:
    """One tqdm bar per run on a terminal; otherwise a line per unfinished run every ``report_every`` s and one as each
    ends.

    Args:
        specs: the runs, in the order of the bars.
        report_every: seconds between progress lines when stdout is not a terminal.
    """

    def __init__(self, specs: list[RunSpec], report_every: float):
        from tqdm.auto import tqdm

        self.specs, self.report_every, self.last = specs, report_every, time.monotonic()
        self.done: dict[int, RunResult] = {}
        self.bars = (
            [
                tqdm(
                    total=s.train.rollouts,
                    desc=f"{s.label} s{s.seed}",
                    position=i,
                    unit="rollout",
                    leave=True,
                    file=sys.stdout,
                )
                for i, s in enumerate(specs)
            ]
            if sys.stdout.isatty()
            else None
        )

    def tick(self) -> None:
        report = self.bars is None and time.monotonic() - self.last >= self.report_every
        for i, s in enumerate(self.specs):
            if i in self.done or not (self.bars or report):
                continue
            n, evals, _ = read_progress(s.run_dir)
            ev = f"eval success {evals[-1]:.2f}" if evals else "no eval yet"
            if self.bars:
                self.bars[i].n = n
                self.bars[i].set_postfix_str(ev)  # refreshes
            else:
                print(
                    f"[{time.strftime('%H:%M:%S')}] {s.label} s{s.seed}: {n}/{s.train.rollouts} rollouts, {ev}",
                    flush=True,
                )
        if report:
            self.last = time.monotonic()

    def finish(self, i: int, r: RunResult) -> None:
        self.done[i] = r
        shown = (
            f"{r.status}, {r.rollouts} rollouts"
            + (f", eval success {r.last_eval:.2f}" if r.last_eval is not None else "")
            + (f": {r.error}" if r.error else "")
        )
        if self.bars:
            self.bars[i].n = r.rollouts
            self.bars[i].set_postfix_str(shown)
        else:
            print(f"[{time.strftime('%H:%M:%S')}] {r.spec.label} s{r.spec.seed}: {shown}", flush=True)

    def close(self) -> None:
        for bar in self.bars or []:
            bar.close()


def format_summary(results: list[RunResult]) -> str:
    """A table of the results: run, seed, status, rollouts, best and last evaluation success, wall time, error.

    Args:
        results: from :func:`run_sweep`.
    """
    w = max([len(r.spec.label) for r in results] + [3])
    show = lambda v: "-" if v is None else f"{v:.2f}"
    lines = [
        f"{'run':{w}s} {'seed':>4s} {'status':11s} {'rollouts':>8s} {'best eval':>9s} {'last eval':>9s} "
        f"{'wall min':>8s}"
    ]
    for r in results:
        line = (
            f"{r.spec.label:{w}s} {r.spec.seed:4d} {r.status:11s} {r.rollouts:8d} {show(r.best_eval):>9s} "
            f"{show(r.last_eval):>9s} {r.wall_time / 60:8.1f}"
        )
        lines.append(line + (f"  {r.error}" if r.error else ""))
    return "\n".join(lines)


__all__ = ["Monitor", "RunResult", "format_summary", "is_complete", "read_progress", "result_of"]
