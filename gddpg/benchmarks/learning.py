"""``gddpg bench learning``: rollouts and wall time until guided-DDPG and DDPG first reach a success rate.

Trains each algorithm on a task for ``--seeds`` seeds (runs in parallel
processes, one torch thread each), then reads every ``progress.csv`` and
prints, per run, the first rollout whose deterministic evaluation reached
``--threshold`` success and the wall time at that point; then the medians
and the ratio DDPG / guided-DDPG of the median rollouts. A run that never
reached the threshold counts as "not reached" (the ratio then becomes a lower
bound, printed with ">="). Runs already complete in ``--out`` are reused.
This is the measurement behind the paper's Table I (1500 vs 7000 rollouts).
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from gddpg.train_cli import parse_env_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="lego-2x2")
    parser.add_argument("--algos", default="guided-ddpg,ddpg", help="comma-separated registered algorithms")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1 per algorithm (>= 1)")
    parser.add_argument("--rollouts", type=int, default=600, help="rollout budget per run (>= 1)")
    parser.add_argument("--threshold", type=float, default=0.9, help="evaluation success rate to reach, in (0, 1]")
    parser.add_argument("--eval-every", type=int, default=20)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--env", action="append", metavar="KEY=VALUE", help="env option for every run (repeatable)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="parallel runs")
    parser.add_argument("--out", type=Path, default=Path("runs/bench_learning"))


def _train(job: tuple[str, int, argparse.Namespace]) -> Path:
    from gddpg.rl.config import TrainConfig
    from gddpg.rl.trainer import make_trainer

    algo, seed, args = job
    out = args.out / f"{algo}_seed{seed}"
    if (out / "checkpoint.pt").exists() and _rows(out) and int(_rows(out)[-1]["rollout"]) >= args.rollouts:
        return out
    train = TrainConfig(rollouts=args.rollouts, seed=seed, eval_every=args.eval_every, eval_episodes=args.eval_episodes, checkpoint_every=50, progress=False, threads=1)
    make_trainer(algo, args.task, None, train, parse_env_options(args.env), out).train()
    return out


def _rows(run: Path) -> list[dict[str, str]]:
    path = run / "progress.csv"
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def first_reaching(rows: list[dict[str, str]], threshold: float) -> tuple[int | None, float | None]:
    """(rollout, wall time in s) of the first evaluation with success >= threshold, or (None, None)."""
    for r in rows:
        if r.get("eval_success") not in (None, "") and float(r["eval_success"]) >= threshold:
            return int(r["rollout"]), float(r["wall_time"])
    return None, None


def run(args: argparse.Namespace) -> int:
    if args.seeds < 1 or args.rollouts < 1 or not 0 < args.threshold <= 1:
        raise ValueError("--seeds and --rollouts must be >= 1 and --threshold in (0, 1]")
    algos = [a for a in args.algos.split(",") if a]
    jobs = [(a, s, args) for a in algos for s in range(args.seeds)]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        list(pool.map(_train, jobs))
    print(f"{args.task}, env {parse_env_options(args.env)}, budget {args.rollouts} rollouts, threshold {args.threshold:.0%} eval success ({args.eval_episodes} episodes every {args.eval_every})")
    medians: dict[str, float | None] = {}
    for algo in algos:
        hits = []
        for seed in range(args.seeds):
            rows = _rows(args.out / f"{algo}_seed{seed}")
            rollout, wall = first_reaching(rows, args.threshold)
            best = max((float(r["eval_success"]) for r in rows if r.get("eval_success")), default=float("nan"))
            hits.append(rollout)
            shown = f"rollout {rollout}, {wall / 60:.1f} min" if rollout else f"not reached (best eval success {best:.2f}, {float(rows[-1]['wall_time']) / 60:.1f} min)"
            print(f"  {algo:12s} seed {seed}: {shown}")
        reached = sorted(h for h in hits if h is not None)
        # median with unreached runs counted as beyond the budget
        padded = sorted(h if h is not None else args.rollouts + 1 for h in hits)
        med = statistics.median(padded)
        medians[algo] = med if med <= args.rollouts else None
        print(f"  {algo:12s} median rollouts: {med if med <= args.rollouts else f'> {args.rollouts}'} ({len(reached)}/{args.seeds} runs reached)")
    if len(algos) >= 2:
        a, b = algos[0], algos[1]
        ma, mb = medians[a], medians[b]
        if ma is None:
            print(f"ratio n/a ({a} did not reach the threshold in the median)")
        elif mb is None:
            print(f"ratio >= {(args.rollouts + 1) / ma:.2f} ({b} median beyond the budget; {b} / {a} median rollouts)")
        else:
            print(f"ratio {mb / ma:.2f} ({b} / {a} median rollouts)")
    return 0
