"""``python -m gddpg bench NAME``: scripts that print figures (never timed tests).

Each benchmark is a module ``gddpg.benchmarks.NAME`` with ``add_arguments``
and ``run``; its last line is the headline figure (for example
``overhead_ratio 1.23``).

Imports of gddpg: gddpg, algorithms, experiments, gps, guided, options, presets, rl, sim, viz.
"""

from __future__ import annotations

import argparse
import importlib

BENCHMARKS = {
    "env": "control and physics steps/s of lego-2x2, overhead against raw mj_step",
    "contact": "contact penetration pressing, pushing and hitting at the protective-stop limits (and beyond)",
    "rl": "gradient updates/s of gddpg's DDPG against Stable-Baselines3's",
    "updates": "ms per gradient update of DDPG, guided-DDPG, TD3 and SAC at their default configs, side by side",
    "pendulum": "DDPG, TD3 and SAC on Pendulum-v1, 20k env steps x 3 seeds, final deterministic returns",
    "learning": "rollouts and minutes until guided-DDPG and DDPG reach 90% evaluation success (Table I)",
    "actor": "guided-DDPG's first actor rollout: its actions against the supervisor's, and a behaviour-cloning-only "
    "actor",
    "critic": "guided-DDPG's first epoch: the critic at the supervisor's actions against the actor's (eq. 15's effect)",
    "epoch": "one epoch's supervisor stage from a checkpoint, executing p or the actor plus p's change: seated, "
    "Q^to against Monte Carlo",
    "supervisor": "trajectory optimization alone on lego-2x2 (torque mode): rollouts until its samples are seated",
    "gps": "backward pass, dual search and dynamics fit at the task's dimensions",
    "viz": "cost of the live meshcat viewer per control step, on and off",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "name",
        choices=sorted(BENCHMARKS),
        help="; ".join(f"{k}: {v}" for k, v in BENCHMARKS.items()).replace("%", "%%"),
    )
    parser.add_argument(
        "rest", nargs=argparse.REMAINDER, help="options of that benchmark (see `gddpg bench NAME -- --help`)"
    )


def run(args: argparse.Namespace) -> int:
    module = importlib.import_module(f"gddpg.benchmarks.{args.name}")
    sub = argparse.ArgumentParser(prog=f"gddpg bench {args.name}", description=BENCHMARKS[args.name])
    module.add_arguments(sub)
    rest = [a for a in args.rest if a != "--"]
    return int(module.run(sub.parse_args(rest)) or 0)
