"""``python -m gddpg replay CHECKPOINT``: the meshcat replay of one evaluation episode, as a self-contained HTML file.

The checkpoint's deterministic policy runs one episode (env options default
to the checkpoint's; ``--env KEY=VALUE`` overrides them, e.g. a tighter
clearance or a hole offset) and the recording is written next to the
checkpoint as ``replay.html`` unless ``--out`` says otherwise.
"""

from __future__ import annotations

import argparse

from gddpg.options import int_arg, out_path


def require_meshcat(what: str) -> None:
    """ValueError saying that ``what`` needs meshcat, unless ``import meshcat`` works."""
    try:
        import meshcat  # noqa: F401
    except ImportError as e:
        raise ValueError(
            f"{what} needs the meshcat package, which cannot be imported here ({e}); install it with: pip "
            "install 'gddpg[viz]' (or pip install meshcat)"
        ) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("checkpoint", help="a checkpoint file or a run directory holding checkpoint.pt")
    parser.add_argument(
        "--out", type=out_path, default=None, help="HTML file to write (default: replay.html beside the checkpoint)"
    )
    parser.add_argument("--seed", type=int_arg, default=0, help="reset seed of the episode (default 0)")
    parser.add_argument(
        "--env", action="append", metavar="KEY=VALUE", help="env option, overriding the checkpoint's (repeatable)"
    )


def run(args: argparse.Namespace) -> int:
    from gddpg.algorithms import load_agent
    from gddpg.options import parse_env_options
    from gddpg.rl.checkpoint import checkpoint_file
    from gddpg.rl.scaling import policy_fn
    from gddpg.sim.env import make_task_env
    from gddpg.viz import record_replay

    # a ValueError here is bad input: gddpg.cli prints it as one line and exits 2
    require_meshcat("replay")
    agent, scaling, info = load_agent(args.checkpoint)
    env = make_task_env(info["task"], {**info["env_options"], **parse_env_options(args.env)})
    if not hasattr(env.unwrapped, "is_seated"):
        raise ValueError(f"replay needs a gddpg assembly task; the checkpoint's task is {info['task']!r}")
    out = args.out or checkpoint_file(args.checkpoint).parent / "replay.html"
    recording = record_replay(
        env,
        policy_fn(agent, scaling),
        seed=args.seed,
        title=f"{info['algo']} after {info['counters']['rollout']} rollouts on {info['task']}",
    )
    path = recording.save_html(out)
    final = env.unwrapped
    print(f"seated {final.is_seated()}, final depth {final.insertion_depth() * 1e3:.3f} mm")
    print(f"wrote {path} ({recording.n_frames} frames; self-contained, opens offline)")
    return 0
