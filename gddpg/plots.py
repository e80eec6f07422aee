"""Figures the notebooks and commands share (matplotlib, no display needed)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def plot_insertion_trace(trace: dict[str, np.ndarray], title: str = "scripted insertion"):
    """Depth and wrist force over one episode (a trace from :func:`gddpg.scripted.record_episode`)."""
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
    import csv
    from pathlib import Path

    with open(Path(run_dir) / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    out: dict[str, np.ndarray] = {}
    for key in rows[0] if rows else []:
        values = [r[key] for r in rows]
        try:
            out[key] = np.array([float(v) if v != "" else np.nan for v in values])
        except ValueError:
            out[key] = np.array(values)
    return out


def plot_learning_curves(runs: dict[str, list], metric: str = "eval_success", threshold: float | None = 0.9, ax=None):
    """Mean and min-max spread over seeds of ``metric`` against rollouts, one line per label.

    Args:
        runs: label -> list of run directories (one per seed).
        metric: a ``progress.csv`` column (``eval_success``, ``eval_return``, ``return``, ...);
            rows where it is blank are skipped.
        threshold: draw this success threshold (None: no line).
        ax: matplotlib axes to draw on (default: a new figure).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    for label, dirs in runs.items():
        curves = []
        for d in dirs:
            p = load_progress(d)
            keep = ~np.isnan(p[metric])
            curves.append((p["rollout"][keep], p[metric][keep]))
        if not curves:
            continue
        grid = curves[0][0] if len({len(c[0]) for c in curves}) == 1 else np.unique(np.concatenate([c[0] for c in curves]))
        ys = np.array([np.interp(grid, x, y) for x, y in curves])
        (line,) = ax.plot(grid, ys.mean(axis=0), label=f"{label} ({len(curves)} seed{'s' if len(curves) > 1 else ''})")
        ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=line.get_color(), alpha=0.2)
    if threshold is not None:
        ax.axhline(threshold, color="tab:purple", ls="--", lw=1.0, alpha=0.7, label=f"success threshold {threshold:g}")
    ax.set_xlabel("rollouts")
    ax.set_ylabel(metric.replace("_", " "))
    ax.legend(fontsize=8)
    return ax
