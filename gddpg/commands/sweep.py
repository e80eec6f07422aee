"""``python -m gddpg sweep``: train a grid of algorithms x seeds in parallel processes (or on a Ray cluster); :mod:`gddpg.experiments.sweep` does the work."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from gddpg.experiments.sweep import format_summary, interrupt_handler, parse_seeds, plan, run_sweep
from gddpg.options import parse_env_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algos", required=True, help="comma-separated: algorithms (ddpg, td3, sac, guided-ddpg) or guided-DDPG variants, each with optional :key=value config overrides")
    parser.add_argument("--task", default="lego-2x2", help="gddpg task or Gymnasium id (default lego-2x2)")
    parser.add_argument("--seeds", default="0", help="0-4, 0,2,5 or 3 (default 0)")
    parser.add_argument("--rollouts", type=int, required=True, help="rollout budget per run; a larger one than before extends the runs")
    parser.add_argument("--out", type=Path, required=True, help="sweep directory: OUT/<entry>/seed<k>/ and OUT/sweep.json")
    parser.add_argument("--env", action="append", metavar="KEY=VALUE", help="env option for every run (repeatable)")
    parser.add_argument("--eval-every", type=int, default=20, help="evaluate every this many rollouts (default 20)")
    parser.add_argument("--eval-episodes", type=int, default=10, help="episodes per evaluation (default 10)")
    parser.add_argument("--checkpoint-every", type=int, default=25, help="checkpoint every this many rollouts (default 25)")
    parser.add_argument("--workers", type=int, default=None, help="parallel processes (default: the CPU count, at most the number of runs)")
    parser.add_argument("--ray", metavar="ADDRESS", help="run on Ray instead: local (start Ray here), auto, or ray://host:10001; Ray 2.61 needs `ray get-auth-token --generate` before `ray start`")


def run(args: argparse.Namespace) -> int:
    # `kill PID` stops a sweep like Ctrl-C does (checkpoints, exit 130): a shell starts a background job
    # (`nohup ... &` in a script) with SIGINT ignored, so SIGTERM is how such a sweep is stopped
    previous = signal.signal(signal.SIGTERM, interrupt_handler)
    try:
        algos = [a for a in args.algos.split(",") if a]
        specs = plan(algos, parse_seeds(args.seeds), args.task, args.rollouts, args.out, parse_env_options(args.env), args.eval_every, args.eval_episodes, args.checkpoint_every)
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
