"""Pendulum-v1 yardstick: DDPG, TD3 and SAC, 20k env steps x 3 seeds, deterministic evaluation.

Run: ``python -m gddpg.benchmarks.pendulum`` (prints a table; the last line is the
worst margin over the targets). The RL Baselines3 Zoo reports about -150 to -160
for tuned DDPG/TD3/SAC on Pendulum-v1 after 20k steps; targets here are
TD3, SAC >= -200 and DDPG >= -250 (median over seeds).

Each algorithm keeps its own defaults except the Zoo's Pendulum tuning, the
``pendulum`` preset (:mod:`gddpg.presets`): it is the usual small-task
setting, while the algorithms' defaults target the assembly tasks.
"""

from __future__ import annotations

import argparse
import statistics
import time

from gddpg.algorithms import get_algorithm, make_trainer
from gddpg.options import int_arg
from gddpg.presets import get_preset
from gddpg.rl import TrainConfig

PRESET = "pendulum"
TARGETS = {"ddpg": -250.0, "td3": -200.0, "sac": -200.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algos", default="ddpg,td3,sac", help="comma-separated algorithms (default: ddpg,td3,sac)")
    parser.add_argument("--seeds", type=int_arg, default=3, help="seeds 0..N-1 per algorithm (default 3)")
    parser.add_argument(
        "--steps", type=int_arg, default=20_000, help="env steps per run (default 20000 = 100 rollouts)"
    )
    parser.add_argument(
        "--eval-episodes", type=int_arg, default=10, help="deterministic evaluation episodes at the end (default 10)"
    )
    parser.add_argument(
        "--out",
        default=None,
        help="keep each run's progress.csv and checkpoint under OUT/ALGO_sSEED (default: nothing kept)",
    )
    parser.add_argument("--threads", type=int_arg, default=1, help="torch threads (default 1)")


def run(args: argparse.Namespace) -> int:
    algos = [a for a in args.algos.split(",") if a]
    for a in algos:
        get_algorithm(a)  # ValueError naming the choices
    if args.seeds < 1 or args.steps < 200:
        raise ValueError("seeds must be >= 1 and steps >= 200")
    print(
        f"Pendulum-v1, {args.steps} env steps, seeds 0..{args.seeds - 1}, {args.eval_episodes} "
        f"deterministic eval episodes; preset {PRESET}"
    )
    results: dict[str, list[float]] = {}
    for algo in algos:
        cfg = get_algorithm(algo).config_cls().replace(**get_preset(PRESET).config_overrides(algo))
        results[algo] = []
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            tc = TrainConfig(
                rollouts=args.steps // 200,
                seed=seed,
                eval_every=0,
                eval_episodes=args.eval_episodes,
                checkpoint_every=0,
                progress=False,
                threads=args.threads,
                preset=PRESET,
            )
            out = None if args.out is None else f"{args.out}/{algo}_s{seed}"
            rows = make_trainer(algo, "Pendulum-v1", cfg, tc, out_dir=out).train()
            results[algo].append(rows[-1]["eval_return"])
            print(
                f"  {algo} seed {seed}: final eval return {rows[-1]['eval_return']:.1f} "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    print()
    print("| algo | " + " | ".join(f"seed {s}" for s in range(args.seeds)) + " | mean | median | target |")
    print("|---|" + "---|" * (args.seeds + 3))
    margins = []
    for algo, rets in results.items():
        med = statistics.median(rets)
        target = TARGETS.get(algo)
        margins.append(med - target if target is not None else float("inf"))
        print(
            f"| {algo} | "
            + " | ".join(f"{r:.1f}" for r in rets)
            + f" | {statistics.mean(rets):.1f} | {med:.1f} | {'' if target is None else f'>= {target:.0f}'} |"
        )
    print(f"worst_median_margin {min(margins):.1f}")
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(prog="python -m gddpg.benchmarks.pendulum", description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(run(p.parse_args()))
