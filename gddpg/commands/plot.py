"""``python -m gddpg plot RUNS --figure {fig5,fig6a,fig6b,fig6c,table1}``: the paper's figures and Table I from a sweep.

Reads ``RUNS/<label>/seed<k>/progress.csv`` (and ``RUNS/sweep.json`` when
present, for the task and the rollout budget), as ``python -m gddpg sweep``
writes them; or, when RUNS is a run set (a ``.json`` file, or a directory
holding ``runs.json``), the runs it names from several sweeps
(:func:`gddpg.experiments.runs.load_runs`). A figure is saved as a PNG
(default ``<figure>.png`` in RUNS, or beside the run set file); ``table1``
prints a Markdown table (rollouts and minutes to the threshold and to
consistent success, with the paper's values) and writes it (default
``table1.md`` there).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gddpg.experiments.analysis import summarize, table1_markdown
from gddpg.experiments.runs import load_runs, read_rows
from gddpg.options import int_arg, out_path

# listed here rather than taken from gddpg.experiments.plots so that parsing the flags does not import pyplot before the
# Agg backend is chosen
FIGURES = ("fig5", "fig6a", "fig6b", "fig6c", "table1")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's flags.

    Args:
        parser: the ``gddpg plot`` parser.
    """
    parser.add_argument(
        "runs_dir",
        type=Path,
        metavar="RUNS",
        help="a sweep's output (RUNS/<label>/seed<k>/progress.csv), or a run set: a runs.json naming each "
        "label's seed directories",
    )
    parser.add_argument(
        "--figure",
        required=True,
        choices=FIGURES,
        help="fig5: supervision variants; fig6a: weight c; fig6b/fig6c: algorithms on Lego / U-joint; table1: "
        "rollouts and minutes to the threshold",
    )
    parser.add_argument(
        "--out",
        type=out_path,
        default=None,
        help="output file (default <figure>.png or table1.md in RUNS, or beside a run set file)",
    )
    parser.add_argument(
        "--metric", default="eval_success", help="progress.csv column to plot / measure (default eval_success)"
    )
    parser.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="value to reach (default 0.9 for a success column; required otherwise for table1)",
    )
    parser.add_argument(
        "--budget",
        type=int_arg,
        default=None,
        help="rollout budget per run: rows past it are not read (default: sweep.json's or the run set's "
        "rollouts, else the most rollouts logged)",
    )


def _columns(run: Path) -> list[str]:
    from gddpg.runlog import read_log

    return read_log(run / "progress.csv")[0]  # a damaged or header-only log is a ValueError naming it


def sweep_setting(sweep: dict) -> str | None:
    """A figure title's setting from ``sweep.json``: the task and its env options, ``"lego-2x2, torque_scale=0.01"``
    (None without a task)."""
    if not sweep.get("task"):
        return None
    return ", ".join([sweep["task"], *(f"{k}={v}" for k, v in sweep.get("env_options", {}).items())])


def run(args: argparse.Namespace) -> int:
    """Write (and for table1 print) the chosen figure or table.

    Args:
        args: the parsed flags of :func:`add_arguments`.
    """
    if args.budget is not None and args.budget < 1:
        raise ValueError(f"--budget must be an integer >= 1 (rollouts per run); got {args.budget}")
    runs, sweep = load_runs(args.runs_dir)
    if not runs:
        raise ValueError(
            f"no runs in {args.runs_dir}: expected {args.runs_dir}/<label>/seed<k>/progress.csv "
            "(python -m gddpg sweep writes them), or a run set (runs.json)"
        )
    home = args.runs_dir if args.runs_dir.is_dir() else args.runs_dir.parent  # where outputs go by default
    lacking = [str(d) for dirs in runs.values() for d in dirs if args.metric not in _columns(d)]
    if lacking:
        columns = sorted({c for dirs in runs.values() for d in dirs for c in _columns(d)})
        raise ValueError(
            f"--metric {args.metric!r} is not a progress.csv column of {', '.join(lacking)}; columns: "
            f"{', '.join(columns)}"
        )
    threshold = args.threshold if args.threshold is not None else (0.9 if "success" in args.metric else None)

    # figures and Table I alike stop at the budget: a run extended past it (train --resume) is cut there
    budget = (
        args.budget
        or sweep.get("rollouts")
        or max(int(rows[-1]["rollout"]) for dirs in runs.values() for rows in map(read_rows, dirs) if rows)
    )
    if args.figure == "table1":
        if threshold is None:
            raise ValueError(
                f"--threshold is needed to measure {args.metric!r} (the 0.9 default is for success columns)"
            )
        text = table1_markdown(summarize(runs, threshold, int(budget), args.metric))
        out = args.out or home / "table1.md"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        print(text, end="")
        print(f"wrote {out}")
        return 0

    import matplotlib

    matplotlib.use("Agg")  # files only: no display needed, and none opened
    import matplotlib.pyplot as plt

    from gddpg.experiments.plots import figure_runs, plot_figure

    fig, ax = plt.subplots(figsize=(7, 4))
    try:
        plot_figure(
            runs,
            args.figure,
            metric=args.metric,
            threshold=threshold,
            ax=ax,
            task=sweep_setting(sweep),
            budget=int(budget),
        )
        fig.tight_layout()
        out = args.out or home / f"{args.figure}.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=120)
    finally:
        plt.close(fig)
    shown = figure_runs(runs, args.figure)[1]
    print(f"wrote {out}: {', '.join(f'{name} ({label}, {len(runs[label])} seeds)' for label, name in shown.items())}")
    return 0
