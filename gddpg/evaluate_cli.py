"""``python -m gddpg evaluate CHECKPOINT --task TASK --episodes K [--clearance C --hole-offset R]``.

The deterministic policy (no exploration noise) runs ``K`` episodes reset
from fixed seeds and prints the mean return, the success rate and (on the
assembly tasks) the mean final insertion depth. TASK and env options default
to the checkpoint's; ``--clearance`` and ``--hole-offset`` (m) are shortcuts
for the adaptability tests (paper Sec. IV-B.4).
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("checkpoint", help="a checkpoint file or a run directory holding checkpoint.pt")
    parser.add_argument("--task", default=None, help="task name or Gymnasium id (default: the checkpoint's)")
    parser.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episodes' resets (default 0)")
    parser.add_argument("--env", action="append", metavar="KEY=VALUE", help="env option, overriding the checkpoint's (repeatable)")
    parser.add_argument("--clearance", type=float, default=None, help="assembly tasks: clearance in m, [0, 0.002] (default: the checkpoint's)")
    parser.add_argument("--hole-offset", type=float, default=None, help="assembly tasks: radius of the unknown hole offset in m (default: the checkpoint's)")


def run(args: argparse.Namespace) -> int:
    from gddpg import make_env
    from gddpg.rl.scaling import Scaling
    from gddpg.rl.trainer import evaluate_policy, load_agent
    from gddpg.train_cli import parse_env_options

    try:
        if args.episodes < 1:
            raise ValueError(f"episodes must be an integer >= 1; got {args.episodes}")
        agent, scaling, info = load_agent(args.checkpoint)
        task = args.task or info["task"]
        options = {**(info["env_options"] if task == info["task"] else {}), **parse_env_options(args.env)}
        options.update({k: v for k, v in (("clearance", args.clearance), ("hole_offset", args.hole_offset)) if v is not None})
        env = make_env(task, **options)
        if Scaling(env.observation_space, env.action_space).obs_dim != scaling.obs_dim or env.action_space.shape[0] != scaling.act_dim:
            raise ValueError(f"task {task!r} has observation/action sizes other than the checkpoint's ({scaling.obs_dim}, {scaling.act_dim})")
    except ValueError as e:
        print(f"gddpg evaluate: error: {e}", file=sys.stderr)
        return 2
    finals: list[dict] = []
    mean_return, success = evaluate_policy(agent, env, scaling, args.episodes, args.seed, final_infos=finals)
    print(f"{info['algo']} checkpoint after {info['counters']['rollout']} rollouts on {task}, {args.episodes} episodes")
    print(f"mean_return {mean_return:.6g}")
    print(f"success_rate {'n/a' if success is None else f'{success:.3f}'}")
    if finals and "insertion_depth" in finals[0]:
        print(f"mean_insertion_depth_mm {1e3 * sum(f['insertion_depth'] for f in finals) / len(finals):.3f}")
    return 0
