"""``python -m gddpg adapt CHECKPOINT``: the adaptability study of the paper's Sec. IV-B.4 (Fig. 9),
:mod:`gddpg.experiments.adapt`, as a table."""

from __future__ import annotations

import argparse
from pathlib import Path

from gddpg.experiments.adapt import (
    DEFAULT_CLEARANCES,
    DEFAULT_OFFSETS_MM,
    DEFAULT_SHAPES,
    adaptability_table,
    format_markdown,
    plot_grid,
)
from gddpg.options import int_arg, out_arg


def _floats(option: str):
    """An argparse type: comma-separated numbers ("" for none), with an error naming ``option``."""

    def parse(text: str) -> list[float]:
        try:
            return [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be comma-separated numbers; got {text!r}") from None

    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "checkpoint",
        help="a checkpoint file or a run directory holding checkpoint.pt (trained on an assembly task); or "
        "'spiral', the spiral-search baseline (on --task with --env)",
    )
    parser.add_argument("--episodes", type=int_arg, default=20, help="episodes per condition (default 20)")
    parser.add_argument("--seed", type=int_arg, default=0, help="seed of the episodes' resets (default 0)")
    parser.add_argument(
        "--offsets",
        type=_floats("--offsets"),
        default=list(DEFAULT_OFFSETS_MM),
        help="hole offset radii in mm, comma-separated, each in [0, the hole's half-width] (default 0 to 5 in "
        "0.5 steps; '' for none)",
    )
    parser.add_argument(
        "--clearances",
        type=_floats("--clearances"),
        default=list(DEFAULT_CLEARANCES),
        help="clearances in m, comma-separated, each in [0, 0.002] (default 1e-4,1e-5,5e-6,1e-6,0; '' for none)",
    )
    parser.add_argument(
        "--no-grid",
        action="store_true",
        help="offsets at the training clearance and clearances at its offset, not every pair",
    )
    parser.add_argument(
        "--task", default="lego-2x2", help="the baseline's task (default lego-2x2; a checkpoint uses its own)"
    )
    parser.add_argument(
        "--env",
        action="append",
        metavar="KEY=VALUE",
        help="the baseline's env option, repeatable (a checkpoint uses its own)",
    )
    parser.add_argument(
        "--shapes",
        type=lambda s: [v.strip() for v in s.split(",") if v.strip()],
        default=list(DEFAULT_SHAPES),
        help=f"other tasks, comma-separated (default {','.join(DEFAULT_SHAPES)}; '' for none)",
    )
    parser.add_argument(
        "--out",
        type=out_arg,
        default=None,
        help="also write the Markdown table to this file, and the grid's figure next to it (same name, .png); "
        "one process writes it at a time (a second exits 2)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    # a ValueError here is bad input: gddpg.cli prints it as one line and exits 2
    if args.episodes < 1:  # before loading the checkpoint: fail fast
        raise ValueError(f"--episodes must be an integer >= 1; got {args.episodes}")
    grid = not args.no_grid
    if args.out is None:
        return _study(args, grid)
    from gddpg.rundir import hold

    out = Path(args.out)
    if out.is_dir():
        raise ValueError(f"--out is the file the table goes to; {str(out)!r} is a directory")
    with hold(out.parent, "--out", file=out.name):  # two studies writing one table would interleave it
        return _study(args, grid)


def _study(args: argparse.Namespace, grid: bool) -> int:
    """Run the study and print (and with --out write) its table."""
    from gddpg.algorithms import load_agent
    from gddpg.experiments.evaluation import BASELINES
    from gddpg.options import parse_env_options

    if str(args.checkpoint) in BASELINES:
        options = parse_env_options(args.env)
        rows = adaptability_table(
            str(args.checkpoint),
            args.episodes,
            args.seed,
            args.offsets,
            args.clearances,
            args.shapes,
            not args.no_progress,
            grid,
            args.task,
            options,
        )
        setting = ", ".join(f"{k}={v}" for k, v in sorted(options.items())) or "default options"
        title = f"Adaptability of the {args.checkpoint} baseline on {args.task} ({setting})"
    else:
        loaded = load_agent(args.checkpoint)
        rows = adaptability_table(
            loaded,
            args.episodes,
            args.seed,
            args.offsets,
            args.clearances,
            args.shapes,
            progress=not args.no_progress,
            grid=grid,
        )
        info = loaded[2]
        title = (
            f"Adaptability of {info['algo']} after {info['counters']['rollout']} rollouts on {info['task']} "
            f"({args.checkpoint})"
        )
    text = format_markdown(rows, title)
    print(text, end="")
    if args.out is not None:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
        print(f"wrote {out}")
        if grid and args.offsets and args.clearances:
            import matplotlib

            matplotlib.use("Agg")
            ax = plot_grid(rows, title)
            figure = out.with_suffix(".png")
            ax.figure.savefig(figure, dpi=120, bbox_inches="tight")
            print(f"wrote {figure}")
    return 0
