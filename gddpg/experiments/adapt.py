"""The adaptability study of the paper's Sec. IV-B.4 (Fig. 9).

A policy trained on one condition (the paper: lego-2x2 at 0.1 mm clearance)
is evaluated, unchanged and deterministically, under three kinds of
uncertainty it never saw: an unknown hole offset (the true hole moves by a
random vector in a disc of radius up to 5 mm; the paper's hole is 16 mm
wide), other shapes of brick and hole (Fig. 9 b-d), and tighter clearances
(10 µm, 1 µm, 0). Every other env option stays the checkpoint's. The
training condition itself is the reference row.

Each condition is one ``gddpg evaluate`` run (:func:`gddpg.experiments.evaluation.evaluate_checkpoint`):
the same episode seeds, the same success rate and mean final insertion depth.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

DEFAULT_OFFSETS_MM = tuple(0.5 * i for i in range(11))  # 0 to 5 mm in 0.5 mm steps
DEFAULT_CLEARANCES = (1e-4, 1e-5, 5e-6, 1e-6, 0.0)  # the training clearance first: the sweep reads on its own
DEFAULT_SHAPES = ("lego-4x2", "lego-4x2-incomplete", "lego-cylinder", "ujoint")
# study -> section heading, in the order the table lists them (the paper's order)
STUDIES = {
    "reference": "Reference: the training condition",
    "offset": "Unknown hole offset (radius of the disc the true hole moves in)",
    "grid": "Unknown hole offset (radius of the disc the true hole moves in) x clearance",
    "shape": "Shapes of brick and hole (Fig. 9)",
    "clearance": "Clearance",
}


@dataclass
class AdaptRow:
    """One condition of the study and its deterministic evaluation."""

    study: str  # a key of STUDIES
    condition: str  # what the table's first column says
    task: str
    env_options: dict[str, Any]
    episodes: int
    success_rate: float | None
    mean_depth_mm: float | None
    mean_return: float
    final_infos: list[dict] = field(
        default_factory=list, repr=False
    )  # each episode's last info (e.g. its ``hole_offset``)
    mean_time_to_seat_s: float | None = None  # over the episodes that seated
    median_peak_force: float | None = None  # median of the episodes' peak wrist force, N


def _um(clearance: float) -> str:
    return f"{clearance * 1e6:g} µm" if clearance else "0"


def _env(task: str, options: dict[str, Any], scaling: Any) -> Any:
    """The condition's env: the checkpoint's sizes checked, or (a baseline: ``scaling`` None) as it stands."""
    from gddpg.experiments.evaluation import checkpoint_env
    from gddpg.sim.env import make_task_env

    return make_task_env(task, options) if scaling is None else checkpoint_env(task, options, scaling)


def fixed_condition(options: dict[str, Any], **changes: Any) -> dict[str, Any]:
    """``options`` with ``changes`` applied, at a fixed clearance: a training ``clearance_range`` or
    ``clearance_choices`` is dropped, since it would override ``clearance``.

    Args:
        options: a checkpoint's env options (``info["env_options"]``).
        changes: the condition's options, e.g. ``hole_offset=0.004, clearance=1e-6``.
    """
    return {**{k: v for k, v in options.items() if k not in ("clearance_range", "clearance_choices")}, **changes}


def _cases(
    info: dict[str, Any],
    scaling: Any,
    offsets_mm: Sequence[float],
    clearances: Sequence[float],
    shapes: Sequence[str],
    grid: bool = False,
) -> list[tuple[str, str, str, dict[str, Any]]]:
    """(study, condition, task, env options) of every row, each checked by building its env (errors name the option)."""
    from gddpg.sim.tasks import TASKS

    task, base = info["task"], dict(info["env_options"])
    if task not in TASKS:
        raise ValueError(
            f"adapt needs a checkpoint trained on a gddpg assembly task ({', '.join(TASKS)}); the "
            f"checkpoint's task is {task!r}"
        )
    env = _env(task, base, scaling).unwrapped  # the env's defaults fill what the checkpoint leaves out
    if env.clearance_range is not None:
        trained_clearance = f"clearance {_um(env.clearance_range[0])} to {_um(env.clearance_range[1])}"
    elif env.clearance_choices is not None:
        trained_clearance = f"clearance one of {', '.join(_um(c) for c in env.clearance_choices)}"
    else:
        trained_clearance = f"clearance {_um(env.clearance)}"
    ref = f"{task} (training: {trained_clearance}, offset radius {1e3 * env.hole_offset:g} mm)"
    env.close()
    for name, values in (("offsets", offsets_mm), ("clearances", clearances)):
        if not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values
        ):  # before the labels format them
            raise ValueError(f"{name} must be numbers; got {list(values)!r}")
    offsets = [
        ("offset", f"offset radius {float(mm):g} mm", task, {**base, "hole_offset": float(mm) / 1000})
        for mm in offsets_mm
    ]
    for shape in shapes:
        if shape not in TASKS:
            raise ValueError(f"shapes must be gddpg tasks ({', '.join(TASKS)}); got {shape!r}")
    # the shapes of Fig. 9 at the nominal hole: offset 0, and the env's clearance where training drew a range
    shaped = [("shape", shape, shape, fixed_condition(base, hole_offset=0.0)) for shape in shapes]
    clears = [("clearance", f"clearance {_um(c)}", task, fixed_condition(base, clearance=c)) for c in clearances]
    # every offset at every clearance: the figure's lines
    pairs = [
        (
            "grid",
            f"offset radius {float(mm):g} mm, clearance {_um(c)}",
            task,
            fixed_condition(base, hole_offset=float(mm) / 1000, clearance=c),
        )
        for c in clearances
        for mm in offsets_mm
    ]
    cases = [("reference", ref, task, base), *(pairs if grid else offsets), *shaped, *([] if grid else clears)]
    option = {
        "offset": "offsets",
        "grid": "offsets/clearances",
        "shape": "shapes",
        "clearance": "clearances",
        "reference": "checkpoint",
    }
    for study, condition, t, opts in [
        *offsets,
        *clears,
        *cases,
    ]:  # each offset and clearance alone first: the error names which
        try:
            _env(t, opts, scaling).close()
        except (ValueError, TypeError) as e:  # the env's own message, prefixed by the option it came from
            raise ValueError(f"{option[study]}: {condition}: {e}") from e
    return cases


def adaptability_table(
    checkpoint: str | os.PathLike | tuple[Any, Any, dict[str, Any]],
    episodes: int = 20,
    seed: int = 0,
    offsets_mm: Sequence[float] = DEFAULT_OFFSETS_MM,
    clearances: Sequence[float] = DEFAULT_CLEARANCES,
    shapes: Sequence[str] = DEFAULT_SHAPES,
    progress: bool = False,
    grid: bool = False,
    task: str = "lego-2x2",
    env_options: dict[str, Any] | None = None,
) -> list[AdaptRow]:
    """Evaluate a checkpoint's deterministic policy under the training condition and each adaptability condition.

    Every option is validated (by building each condition's env) before any
    episode runs, so a bad value fails at once with ValueError naming it.

    Args:
        checkpoint: a checkpoint file, a run directory, what :func:`gddpg.algorithms.load_agent`
            returned, or the name of a baseline controller (:data:`gddpg.experiments.evaluation.BASELINES`,
            e.g. ``"spiral"``), which then runs on ``task`` with ``env_options``.
        episodes: episodes per condition, >= 1 (the same reset seeds for every condition).
        seed: seed of the episodes' resets (as ``gddpg evaluate --seed``).
        offsets_mm: radii of the unknown hole offset, mm, each in [0, the hole's half-width].
        clearances: clearances, m, each in the env's range [0, 2e-3].
        shapes: other tasks (``gddpg.sim.tasks.TASKS``) with the checkpoint's observation/action sizes,
            each at the nominal hole (offset 0; the env's clearance where training drew a range).
        progress: show a tqdm bar over the conditions.
        grid: every offset at every clearance (study "grid") in place of the
            offsets at the training clearance and the clearances at its offset.
        task, env_options: the training condition of a baseline controller
            (ignored for a checkpoint, whose own task and options are used).

    Returns:
        one :class:`AdaptRow` per condition: the reference, then the offsets
        (or the grid), the shapes and the clearances, each in the order given.
    """
    from tqdm.auto import tqdm

    from gddpg.algorithms import load_agent
    from gddpg.experiments.evaluation import BASELINES, check_episodes, evaluate_baseline, evaluate_checkpoint

    check_episodes(episodes)
    baseline = checkpoint if isinstance(checkpoint, str) and checkpoint in BASELINES else None
    if baseline:
        agent, scaling, info = None, None, {"task": task, "env_options": dict(env_options or {})}
    else:
        agent, scaling, info = checkpoint if isinstance(checkpoint, tuple) else load_agent(checkpoint)
    rows = []
    for study, condition, t, opts in tqdm(
        _cases(info, scaling, offsets_mm, clearances, shapes, grid), desc="adapt", unit="case", disable=not progress
    ):
        env = _env(t, opts, scaling)
        r = (
            evaluate_baseline(baseline, env, episodes, seed)
            if baseline
            else evaluate_checkpoint(agent, scaling, env, episodes, seed)
        )
        env.close()
        rows.append(
            AdaptRow(
                study,
                condition,
                t,
                opts,
                episodes,
                r.success_rate,
                r.mean_depth_mm,
                r.mean_return,
                r.final_infos,
                r.mean_time_to_seat_s,
                r.median_peak_force,
            )
        )
    return rows


def format_markdown(rows: Sequence[AdaptRow], title: str | None = None) -> str:
    """The rows as Markdown: a section per study (in the rows' order), columns condition / success rate /
    mean time to seat s / median peak force N / mean depth mm / episodes ("n/a" where not reported).

    Args:
        rows: from :func:`adaptability_table`.
        title: a first-level heading above the sections, or None for none.
    """
    lines = [f"# {title}", ""] if title else []
    study = None
    for r in rows:
        if r.study != study:
            study = r.study
            lines += ([""] if lines and lines[-1] else []) + [
                f"## {STUDIES[study]}",
                "",
                "| condition | success rate | mean time to seat s | median peak force N | mean depth mm | episodes |",
                "|---|---|---|---|---|---|",
            ]

        def fmt(v: float | None, spec: str) -> str:
            return "n/a" if v is None else format(v, spec)

        lines.append(
            f"| {r.condition} | {fmt(r.success_rate, '.3f')} | {fmt(r.mean_time_to_seat_s, '.2f')} | "
            f"{fmt(r.median_peak_force, '.1f')} | {fmt(r.mean_depth_mm, '.3f')} | {r.episodes} |"
        )
    return "\n".join(lines) + "\n"


def plot_grid(rows: Sequence[AdaptRow], title: str | None = None, ax=None):
    """Success rate against the offset radius, one line per clearance, from the rows of study "grid"; returns the
    axes."""
    import matplotlib.pyplot as plt

    grid = [r for r in rows if r.study == "grid"]
    if not grid:
        raise ValueError("plot_grid needs the rows of study 'grid' (adaptability_table(..., grid=True))")
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    for c in dict.fromkeys(r.env_options["clearance"] for r in grid):
        line = [r for r in grid if r.env_options["clearance"] == c]
        ax.plot(
            [1e3 * r.env_options["hole_offset"] for r in line],
            [r.success_rate for r in line],
            marker="o",
            label=f"clearance {_um(c)}",
        )
    ax.set_xlabel("offset radius of the unknown hole, mm")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title, fontsize=9)
    return ax
