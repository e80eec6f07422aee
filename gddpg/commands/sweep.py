"""``python -m gddpg sweep``: train a grid of algorithms x seeds in parallel processes (or on a Ray cluster);
:mod:`gddpg.experiments.sweep` does the work.

Every flag and every ``algo:key=value`` override is checked before the first
run starts (exit 2, one line); a grid of more than ``--max-runs`` runs is
refused with its size. The sweep holds the lock on ``--out`` (and each run on
its directory): a second sweep or ``gddpg train`` there exits 2 naming this one's pid.
"""

from __future__ import annotations

import argparse
import signal
import sys

from gddpg.experiments.sweep import MAX_RUNS, check_grid, check_sweep_out, parse_seeds, plan, run_sweep, seed_ranges
from gddpg.experiments.sweep_executors import interrupt_handler
from gddpg.experiments.sweep_monitor import format_summary
from gddpg.options import int_arg, out_arg, parse_env_options
from gddpg.presets import DEFAULT_PRESET, PRESETS, describe


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--algos",
        required=True,
        help="comma-separated: algorithms (ddpg, td3, sac, guided-ddpg) or guided-DDPG variants, each with "
        "optional :key=value config overrides",
    )
    parser.add_argument("--task", default="lego-2x2", help="gddpg task or Gymnasium id (default lego-2x2)")
    parser.add_argument("--seeds", default="0", help="0-4, 0,2,5 or 3 (default 0)")
    parser.add_argument(
        "--rollouts",
        type=int_arg,
        required=True,
        help="rollout budget per run; a larger one than before extends the runs",
    )
    parser.add_argument(
        "--out", type=out_arg, required=True, help="sweep directory: OUT/<entry>/seed<k>/ and OUT/sweep.json"
    )
    parser.add_argument("--env", action="append", metavar="KEY=VALUE", help="env option for every run (repeatable)")
    parser.add_argument(
        "--preset",
        choices=list(PRESETS),
        default=DEFAULT_PRESET,
        help=(
            f"named setting beneath --env and every entry's overrides (default {DEFAULT_PRESET}): {describe()}"
        ).replace("%", "%%"),
    )
    parser.add_argument("--eval-every", type=int_arg, default=20, help="evaluate every this many rollouts (default 20)")
    parser.add_argument("--eval-episodes", type=int_arg, default=10, help="episodes per evaluation (default 10)")
    parser.add_argument(
        "--checkpoint-every", type=int_arg, default=25, help="checkpoint every this many rollouts (default 25)"
    )
    parser.add_argument(
        "--workers",
        type=int_arg,
        default=None,
        help="parallel processes, >= 1 (default: the CPU count, at most the number of runs)",
    )
    parser.add_argument(
        "--max-runs", type=int_arg, default=MAX_RUNS, help=f"refuse a grid of more runs than this (default {MAX_RUNS})"
    )
    parser.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run on Ray instead: local (start Ray here), auto, or ray://host:10001; Ray 2.61 needs "
        "`ray get-auth-token --generate` before `ray start`",
    )


def run(args: argparse.Namespace) -> int:
    # `kill PID` stops a sweep like Ctrl-C does (checkpoints, exit 130): a shell starts a background job
    # (`nohup ... &` in a script) with SIGINT ignored, so SIGTERM is how such a sweep is stopped
    previous = signal.signal(signal.SIGTERM, interrupt_handler)
    try:
        # the cheap checks first: a grid of 10^8 runs is refused before anything is expanded
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers must be an integer >= 1 (parallel processes); got {args.workers}")
        if args.max_runs < 1:
            raise ValueError(f"--max-runs must be an integer >= 1; got {args.max_runs}")
        algos = [a for a in args.algos.split(",") if a]
        check_grid(len(algos), sum(map(len, seed_ranges(args.seeds))), args.max_runs)
        out = check_sweep_out(args.out)
        seeds = parse_seeds(args.seeds, args.max_runs)
        specs = plan(
            algos,
            seeds,
            args.task,
            args.rollouts,
            out,
            parse_env_options(args.env),
            args.eval_every,
            args.eval_episodes,
            args.checkpoint_every,
            args.preset,
        )
        results = run_sweep(specs, workers=args.workers, ray_address=args.ray)
    except (ValueError, ImportError) as e:
        print(f"gddpg sweep: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # a second Ctrl-C while the runs were saving their checkpoints
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(format_summary(results))
    if any(r.status in ("interrupted", "not started") for r in results):
        print("interrupted: rerun the same command to resume", file=sys.stderr)
        return 130
    return 1 if any(r.status == "failed" for r in results) else 0
