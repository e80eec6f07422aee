"""``python -m gddpg evaluate CHECKPOINT --task TASK --episodes K [--clearance C --hole-offset R]``.

The deterministic policy (no exploration noise) runs ``K`` episodes reset
from fixed seeds and prints the mean return, the success rate and (on the
assembly tasks) the mean final insertion depth. TASK and env options default
to the checkpoint's (another ``--task`` keeps every other option of the
checkpoint, e.g. its ``torque_scale``; ``--env`` overrides one); ``--clearance`` and ``--hole-offset`` (m) are shortcuts
for the adaptability tests (paper Sec. IV-B.4; ``gddpg adapt`` runs the whole study).
The work is :mod:`gddpg.experiments.evaluation`'s.
"""

from __future__ import annotations

import argparse

from gddpg.experiments.evaluation import (
    BASELINES,
    check_episodes,
    checkpoint_env,
    evaluate_baseline,
    evaluate_checkpoint,
)
from gddpg.options import int_arg


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "checkpoint",
        help="a checkpoint file or a run directory holding checkpoint.pt; or a baseline controller: "
        f"{', '.join(BASELINES)} (then --task and --env set the env)",
    )
    parser.add_argument("--task", default=None, help="task name or Gymnasium id (default: the checkpoint's)")
    parser.add_argument("--episodes", type=int_arg, default=10, help="episodes (default 10)")
    parser.add_argument("--seed", type=int_arg, default=0, help="seed of the episodes' resets (default 0)")
    parser.add_argument(
        "--env", action="append", metavar="KEY=VALUE", help="env option, overriding the checkpoint's (repeatable)"
    )
    parser.add_argument(
        "--clearance",
        type=float,
        default=None,
        help="assembly tasks: clearance in m, [0, 0.002] (default: the checkpoint's)",
    )
    parser.add_argument(
        "--hole-offset",
        type=float,
        default=None,
        help="assembly tasks: radius of the unknown hole offset in m (default: the checkpoint's)",
    )


def run(args: argparse.Namespace) -> int:
    from gddpg.algorithms import load_agent
    from gddpg.options import parse_env_options

    # a ValueError here is bad input: gddpg.cli prints it as one line and exits 2
    check_episodes(args.episodes)
    if str(args.checkpoint) in BASELINES:
        from gddpg.sim.env import make_task_env

        task, options = args.task or "lego-2x2", parse_env_options(args.env)
        options.update(
            {k: v for k, v in (("clearance", args.clearance), ("hole_offset", args.hole_offset)) if v is not None}
        )
        env = make_task_env(task, options)
        result = evaluate_baseline(str(args.checkpoint), env, args.episodes, args.seed)
        print(f"{args.checkpoint} baseline on {task}, {args.episodes} episodes")
    else:
        agent, scaling, info = load_agent(args.checkpoint)
        task = args.task or info["task"]
        options = {
            **info["env_options"],
            **parse_env_options(args.env),
        }  # another --task keeps the checkpoint's other options
        options.update(
            {k: v for k, v in (("clearance", args.clearance), ("hole_offset", args.hole_offset)) if v is not None}
        )
        env = checkpoint_env(task, options, scaling)
        result = evaluate_checkpoint(agent, scaling, env, args.episodes, args.seed)
        print(
            f"{info['algo']} checkpoint after {info['counters']['rollout']} rollouts on {task}, "
            f"{args.episodes} episodes"
        )
    print(f"env options {', '.join(f'{k}={v}' for k, v in sorted(options.items())) or '(defaults)'}")
    print(f"mean_return {result.mean_return:.6g}")
    print(f"success_rate {'n/a' if result.success_rate is None else f'{result.success_rate:.3f}'}")
    if result.mean_depth_mm is not None:
        print(f"mean_insertion_depth_mm {result.mean_depth_mm:.3f}")
    if result.median_peak_force is not None:
        print(
            "mean_time_to_seat_s "
            f"{'n/a' if result.mean_time_to_seat_s is None else f'{result.mean_time_to_seat_s:.2f}'}"
        )
        print(f"median_peak_force_n {result.median_peak_force:.1f}")
    if result.hard_impacts is not None:
        speed = "n/a" if result.median_impact_speed is None else f"{result.median_impact_speed:.4f}"
        print(f"median_impact_speed_m_s {speed}")
        print(f"episodes_impact_above_honest_speed {result.hard_impacts}")
    return 0
