"""``gddpg bench learning``: rollouts and wall time until guided-DDPG and DDPG first reach a success rate.

Trains each algorithm on a task for ``--seeds`` seeds with
:func:`gddpg.experiments.sweep.run_sweep` (parallel processes, one torch thread each;
layout ``OUT/<algo>/seed<k>/``), then prints the Table I summary of
:mod:`gddpg.experiments.analysis` (rollouts and minutes to the first deterministic
evaluation at ``--threshold`` success and to consistent success, median and
range over seeds; unreached seeds count as beyond the budget) and the ratio
DDPG / guided-DDPG of the median rollouts (a lower bound, ">=", when DDPG
never reached it). Runs already complete in ``--out``
are reused, interrupted ones resumed.
This is the measurement behind the paper's Table I (1500 vs 7000 rollouts).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from gddpg.options import int_arg, out_path, parse_env_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="lego-2x2")
    parser.add_argument(
        "--algos",
        default="guided-ddpg,ddpg",
        help="comma-separated algorithms or variants (gddpg sweep's --algos entries)",
    )
    parser.add_argument("--seeds", type=int_arg, default=3, help="seeds 0 .. N-1 per algorithm (>= 1)")
    parser.add_argument("--rollouts", type=int_arg, default=600, help="rollout budget per run (>= 1)")
    parser.add_argument("--threshold", type=float, default=0.9, help="evaluation success rate to reach, in (0, 1]")
    parser.add_argument("--eval-every", type=int_arg, default=20)
    parser.add_argument("--eval-episodes", type=int_arg, default=10)
    parser.add_argument("--env", action="append", metavar="KEY=VALUE", help="env option for every run (repeatable)")
    parser.add_argument("--workers", type=int_arg, default=min(2, os.cpu_count() or 1), help="parallel runs")
    parser.add_argument("--out", type=out_path, default=Path("runs/bench_learning"))


def run(args: argparse.Namespace) -> int:
    if args.seeds < 1 or args.rollouts < 1 or not 0 < args.threshold <= 1:
        raise ValueError("--seeds and --rollouts must be >= 1 and --threshold in (0, 1]")
    from gddpg.experiments.analysis import summarize, table1_markdown
    from gddpg.experiments.runs import find_runs
    from gddpg.experiments.sweep import plan, run_sweep
    from gddpg.experiments.sweep_monitor import format_summary

    algos = [a for a in args.algos.split(",") if a]
    specs = plan(
        algos,
        list(range(args.seeds)),
        args.task,
        args.rollouts,
        args.out,
        parse_env_options(args.env),
        args.eval_every,
        args.eval_episodes,
        checkpoint_every=50,
    )
    results = run_sweep(specs, workers=args.workers)
    if any(r.status not in ("done", "skipped") for r in results):
        print(format_summary(results))
        return 130 if any(r.status == "interrupted" for r in results) else 1
    print(
        f"{args.task}, env {parse_env_options(args.env)}, budget {args.rollouts} rollouts, threshold "
        f"{args.threshold:.0%} eval success ({args.eval_episodes} episodes every {args.eval_every})"
    )
    runs = {label: dirs for label, dirs in find_runs(args.out).items() if label in algos}
    summary = summarize(runs, args.threshold, args.rollouts)
    print(table1_markdown(summary, paper=False))  # includes the DDPG / guided-DDPG ratio when both ran
    return 0
