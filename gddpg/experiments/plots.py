"""Figures the notebooks and commands share (matplotlib, no display needed)."""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np


def plot_insertion_trace(trace: dict[str, np.ndarray], title: str = "scripted insertion"):
    """Depth and wrist force over one episode (a trace from :func:`gddpg.sim.scripted.record_episode`)."""
    fig, (ax_depth, ax_force) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t = trace["time"]
    ax_depth.plot(t, trace["depth"] * 1e3, color="tab:red")
    ax_depth.set_ylabel("insertion depth (mm)")
    ax_depth.axhline(0.0, color="gray", lw=0.8, ls="--")
    ax_depth.set_title(title)
    wrench = trace["wrench"]
    for i, name in enumerate("xyz"):
        ax_force.plot(t, wrench[:, i], label=f"F{name} (sensor frame)")
    ax_force.plot(t, np.linalg.norm(trace["contact"], axis=1), color="k", lw=1.0, ls=":", label="|contact force|")
    ax_force.set_ylabel("force (N)")
    ax_force.set_xlabel("time (s)")
    ax_force.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def load_progress(run_dir) -> dict[str, np.ndarray]:
    """A run's ``progress.csv`` as float arrays by column (blank cells are NaN; text columns are kept as strings)."""
    from gddpg.experiments.runs import read_rows

    rows = read_rows(run_dir)
    out: dict[str, np.ndarray] = {}
    for key in rows[0] if rows else []:
        values = [r[key] for r in rows]
        try:
            out[key] = np.array([float(v) if v != "" else np.nan for v in values])
        except ValueError:
            out[key] = np.array(values)
    return out


def plot_learning_curves(
    runs: dict[str, list],
    metric: str = "eval_success",
    threshold: float | None = 0.9,
    ax=None,
    names: dict[str, str] | None = None,
    budget: int | None = None,
):
    """Mean and min-max spread over seeds of ``metric`` against rollouts, one line per label.

    Where a label's seeds ran different lengths, each rollout's mean and
    spread are over the seeds that reached it (a short run is not extended).

    Args:
        runs: label -> list of run directories (one per seed).
        metric: a ``progress.csv`` column (``eval_success``, ``eval_return``, ``return``, ...);
            rows where it is blank are skipped.
        threshold: draw this success threshold (None: no line).
        ax: matplotlib axes to draw on (default: a new figure).
        names: label -> the name shown in the legend (default: the label itself).
        budget: draw rollouts up to this one only (a run extended past the budget is cut there, as in Table I);
            None: all.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    styles = ("-", "--", "-.", ":")  # curves that coincide (identical runs) stay visible
    for k, (label, dirs) in enumerate(runs.items()):
        curves = []
        for d in dirs:
            p = load_progress(d)
            if not p:  # a run that has not logged a rollout yet
                continue
            keep = ~np.isnan(p[metric]) & (p["rollout"] <= (budget if budget is not None else np.inf))
            if keep.any():
                curves.append((p["rollout"][keep], p[metric][keep]))
        if not curves:
            continue
        grid = (
            curves[0][0] if len({len(c[0]) for c in curves}) == 1 else np.unique(np.concatenate([c[0] for c in curves]))
        )
        # a seed counts only over the rollouts it ran: past a shorter run's end the mean and band are the others'
        ys = np.array([np.where((grid >= x[0]) & (grid <= x[-1]), np.interp(grid, x, y), np.nan) for x, y in curves])
        (line,) = ax.plot(
            grid,
            np.nanmean(ys, axis=0),
            ls=styles[k % len(styles)],
            label=f"{(names or {}).get(label, label)} ({len(curves)} seed{'s' if len(curves) > 1 else ''})",
        )
        ax.fill_between(grid, np.nanmin(ys, axis=0), np.nanmax(ys, axis=0), color=line.get_color(), alpha=0.2)
    if threshold is not None:
        ax.axhline(threshold, color="k", ls="--", lw=1.0, alpha=0.5, label=f"success threshold {threshold:g}")
    ax.set_xlabel("rollouts")
    ax.set_ylabel(metric.replace("_", " "))
    ax.legend(fontsize=8)
    return ax


@dataclass(frozen=True)
class FigureSpec:
    """What one of the paper's learning-curve figures shows.

    Args:
        title: the title's start (the task and seed count are appended).
        task: a substring of the task the paper ran it on (a different task in sweep.json gives a warning).
        curves: (display name, accepted sweep labels, first match wins), in legend order.
    """

    title: str
    task: str
    curves: tuple[tuple[str, tuple[str, ...]], ...]


# SAC at the paper's "tuned reward scale as 10" (Comparison of Different Algorithms) is shown where a sweep ran it
# beside the default scale
_ALGOS = (
    ("guided-DDPG", ("guided-ddpg",)),
    ("DDPG", ("ddpg",)),
    ("TD3", ("td3",)),
    ("SAC", ("sac:reward_scale=10", "sac")),
)

FIGURES: dict[str, FigureSpec] = {
    "fig5": FigureSpec(
        "Fig. 5: supervision variants",
        "lego",
        (
            ("guided-DDPG", ("guided-ddpg",)),
            ("w/o critic guidance", ("no-critic-guidance",)),
            ("w/o policy guidance", ("no-actor-guidance",)),
            ("DDPG + supervision in replay", ("ddpg-supervision-in-replay",)),
            ("DDPG", ("ddpg",)),
            # beyond the paper's figure: eq. (15) as printed, and Alg. 1's schedule without trajectory optimization
            ("eq. (15) as printed", ("critic-regression",)),
            ("DDPG schedule, no supervisor", ("ddpg-schedule",)),
        ),
    ),
    # c = 1 is guided-DDPG's default, so a plain guided-ddpg run is the c = 1 curve
    "fig6a": FigureSpec(
        "Fig. 6a: supervision weight c",
        "lego",
        (
            ("c = 1", ("guided-ddpg:c=1", "guided-ddpg")),
            ("c = 10", ("guided-ddpg:c=10",)),
            ("c = 100", ("guided-ddpg:c=100",)),
        ),
    ),
    "fig6b": FigureSpec("Fig. 6b: algorithms on Lego", "lego", _ALGOS),
    "fig6c": FigureSpec("Fig. 6c: algorithms on the U-shape joint", "ujoint", _ALGOS),
}


def canonical_label(label: str) -> tuple[str, frozenset]:
    """A sweep label as (base, overrides) so that ``guided-ddpg:c=10`` and ``guided-ddpg:c=10.0`` compare equal.

    Args:
        label: ``NAME`` or ``NAME:KEY=VALUE[,KEY=VALUE...]`` (``,`` or ``:`` between overrides).
    """
    base, _, rest = label.partition(":")
    items = set()
    for item in re.split(r"[,:]", rest) if rest else []:
        key, _, value = item.partition("=")
        try:
            items.add((key.strip(), float(value)))
        except ValueError:
            items.add((key.strip(), value.strip()))
    return base.strip(), frozenset(items)


def figure_runs(runs: dict[str, list], figure: str) -> tuple[dict[str, list], dict[str, str], list[str]]:
    """The runs one figure shows, in its legend order: (label -> run dirs, label -> display name, display names
    missing).

    Args:
        runs: label -> run directories (:func:`gddpg.experiments.runs.find_runs`).
        figure: a key of :data:`FIGURES`.
    """
    if figure not in FIGURES:
        raise ValueError(f"figure must be one of {', '.join(FIGURES)}; got {figure!r}")
    by_canon = {canonical_label(label): label for label in runs}
    chosen: dict[str, list] = {}
    names: dict[str, str] = {}
    missing: list[str] = []
    for name, accepted in FIGURES[figure].curves:
        label = next(
            (by_canon[c] for c in map(canonical_label, accepted) if c in by_canon and by_canon[c] not in chosen), None
        )
        if label is None:
            missing.append(f"{name} ({' or '.join(accepted)})")
        else:
            chosen[label], names[label] = runs[label], name
    return chosen, names, missing


def plot_figure(
    runs: dict[str, list],
    figure: str,
    metric: str = "eval_success",
    threshold: float | None = 0.9,
    ax=None,
    task: str | None = None,
    budget: int | None = None,
):
    """One of the paper's learning-curve figures (Fig. 5, 6a, 6b, 6c) from sweep runs: mean and min-max band over seeds
    against rollouts.

    Labels of the figure that are missing from ``runs`` are skipped with a warning; other labels in ``runs`` are
    ignored.

    Args:
        runs: label -> run directories (:func:`gddpg.experiments.runs.find_runs`).
        figure: ``fig5``, ``fig6a``, ``fig6b`` or ``fig6c`` (:data:`FIGURES`).
        metric: the ``progress.csv`` column on the y axis.
        threshold: the success threshold line (None: none).
        ax: matplotlib axes to draw on (default: a new figure).
        task: the runs' task, for the title (and a warning when it is not the paper's for this figure).
        budget: draw rollouts up to this one only (None: all); see :func:`plot_learning_curves`.

    Raises:
        ValueError: when none of the figure's labels is in ``runs``.
    """
    chosen, names, missing = figure_runs(runs, figure)
    spec = FIGURES[figure]
    if not chosen:
        raise ValueError(
            f"{figure} shows {', '.join(' or '.join(a) for _, a in spec.curves)}; none of them is among "
            f"the runs found ({', '.join(runs) or 'none'})"
        )
    if missing:
        warnings.warn(f"{figure}: no runs for {', '.join(missing)}; skipped", stacklevel=2)
    if task is not None and spec.task not in task.lower():
        warnings.warn(f"{figure}: the paper ran it on {spec.task}; these runs are on {task}", stacklevel=2)
    ax = plot_learning_curves(chosen, metric=metric, threshold=threshold, ax=ax, names=names, budget=budget)
    counts = sorted({len(d) for d in chosen.values()})
    seeds = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    ax.set_title(f"{spec.title} ({task + ', ' if task else ''}{seeds} seed{'' if counts == [1] else 's'})")
    return ax
