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
