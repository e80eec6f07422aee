"""``python -m gddpg adapt CHECKPOINT``: the adaptability study of the paper's Sec. IV-B.4 (Fig. 9).

A policy trained on one condition (the paper: lego-2x2 at 0.1 mm clearance)
is evaluated, unchanged and deterministically, under three kinds of
uncertainty it never saw: an unknown hole offset (the true hole moves by a
random vector in a disc of radius up to 5 mm; the paper's hole is 16 mm
wide), other shapes of brick and hole (Fig. 9 b-d), and tighter clearances
(10 µm, 1 µm, 0). Every other env option stays the checkpoint's. The
training condition itself is the reference row.

Each condition is one ``gddpg evaluate`` run (:func:`gddpg.evaluate_cli.evaluate_checkpoint`):
the same episode seeds, the same success rate and mean final insertion depth.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

DEFAULT_OFFSETS_MM = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
DEFAULT_CLEARANCES = (1e-4, 1e-5, 1e-6, 0.0)  # the training clearance first: the sweep reads on its own
DEFAULT_SHAPES = ("lego-4x2", "lego-4x2-incomplete", "lego-cylinder")
# study -> section heading, in the order the table lists them (the paper's order)
STUDIES = {
    "reference": "Reference: the training condition",
    "offset": "Unknown hole offset (radius of the disc the true hole moves in)",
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
    final_infos: list[dict] = field(default_factory=list, repr=False)  # each episode's last info (e.g. its ``hole_offset``)


def _um(clearance: float) -> str:
    return f"{clearance * 1e6:g} µm" if clearance else "0"


def _cases(info: dict[str, Any], scaling: Any, offsets_mm: Sequence[float], clearances: Sequence[float], shapes: Sequence[str]) -> list[tuple[str, str, str, dict[str, Any]]]:
    """(study, condition, task, env options) of every row, each checked by building its env (errors name the option)."""
    from gddpg.evaluate_cli import checkpoint_env
    from gddpg.tasks import TASKS

    task, base = info["task"], dict(info["env_options"])
    if task not in TASKS:
        raise ValueError(f"adapt needs a checkpoint trained on a gddpg assembly task ({', '.join(TASKS)}); the checkpoint's task is {task!r}")
    env = checkpoint_env(task, base, scaling).unwrapped  # the env's defaults fill what the checkpoint leaves out
    ref = f"{task} (training: clearance {_um(env.clearance)}, offset radius {1e3 * env.hole_offset:g} mm)"
    env.close()
    for name, values in (("offsets", offsets_mm), ("clearances", clearances)):
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):  # before the labels format them
            raise ValueError(f"{name} must be numbers; got {list(values)!r}")
    cases = [("reference", ref, task, base)]
    cases += [("offset", f"offset radius {float(mm):g} mm", task, {**base, "hole_offset": float(mm) / 1000}) for mm in offsets_mm]
    for shape in shapes:
        if shape not in TASKS:
            raise ValueError(f"shapes must be gddpg tasks ({', '.join(TASKS)}); got {shape!r}")
        cases.append(("shape", shape, shape, base))
    cases += [("clearance", f"clearance {_um(c)}", task, {**base, "clearance": c}) for c in clearances]
    option = {"offset": "offsets", "shape": "shapes", "clearance": "clearances", "reference": "checkpoint"}
    for study, condition, t, opts in cases:
        try:
            checkpoint_env(t, opts, scaling).close()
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
) -> list[AdaptRow]:
    """Evaluate a checkpoint's deterministic policy under the training condition and each adaptability condition.

    Every option is validated (by building each condition's env) before any
    episode runs, so a bad value fails at once with ValueError naming it.

    Args:
        checkpoint: a checkpoint file, a run directory, or what :func:`gddpg.rl.trainer.load_agent` returned.
        episodes: episodes per condition, >= 1 (the same reset seeds for every condition).
        seed: seed of the episodes' resets (as ``gddpg evaluate --seed``).
        offsets_mm: radii of the unknown hole offset, mm, each in [0, the hole's half-width].
        clearances: clearances, m, each in the env's range [0, 2e-3].
        shapes: other tasks (``gddpg.tasks.TASKS``) with the checkpoint's observation/action sizes.
        progress: show a tqdm bar over the conditions.

    Returns:
        one :class:`AdaptRow` per condition: the reference, then the offsets,
        the shapes and the clearances, each in the order given.
    """
    from tqdm.auto import tqdm

    from gddpg.evaluate_cli import check_episodes, checkpoint_env, evaluate_checkpoint
    from gddpg.rl.trainer import load_agent

    check_episodes(episodes)
    agent, scaling, info = checkpoint if isinstance(checkpoint, tuple) else load_agent(checkpoint)
    rows = []
    for study, condition, task, opts in tqdm(_cases(info, scaling, offsets_mm, clearances, shapes), desc="adapt", unit="case", disable=not progress):
        env = checkpoint_env(task, opts, scaling)
        r = evaluate_checkpoint(agent, scaling, env, episodes, seed)
        env.close()
        rows.append(AdaptRow(study, condition, task, opts, episodes, r.success_rate, r.mean_depth_mm, r.mean_return, r.final_infos))
    return rows


def format_markdown(rows: Sequence[AdaptRow], title: str | None = None) -> str:
    """The rows as Markdown: a section per study (in the rows' order), columns condition / success rate / mean depth mm / episodes.

    Args:
        rows: from :func:`adaptability_table`.
        title: a first-level heading above the sections, or None for none.
    """
    lines = [f"# {title}", ""] if title else []
    study = None
    for r in rows:
        if r.study != study:
            study = r.study
            lines += ([""] if lines and lines[-1] else []) + [f"## {STUDIES[study]}", "", "| condition | success rate | mean depth mm | episodes |", "|---|---|---|---|"]
        rate = "n/a" if r.success_rate is None else f"{r.success_rate:.3f}"
        depth = "n/a" if r.mean_depth_mm is None else f"{r.mean_depth_mm:.3f}"
        lines.append(f"| {r.condition} | {rate} | {depth} | {r.episodes} |")
    return "\n".join(lines) + "\n"


def _floats(option: str):
    """An argparse type: comma-separated numbers ("" for none), with an error naming ``option``."""

    def parse(text: str) -> list[float]:
        try:
            return [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be comma-separated numbers; got {text!r}") from None

    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("checkpoint", help="a checkpoint file or a run directory holding checkpoint.pt (trained on an assembly task)")
    parser.add_argument("--episodes", type=int, default=20, help="episodes per condition (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episodes' resets (default 0)")
    parser.add_argument(
        "--offsets", type=_floats("--offsets"), default=list(DEFAULT_OFFSETS_MM), help="hole offset radii in mm, comma-separated, each in [0, the hole's half-width] (default 0,1,2,3,4,5; '' for none)"
    )
    parser.add_argument(
        "--clearances", type=_floats("--clearances"), default=list(DEFAULT_CLEARANCES), help="clearances in m, comma-separated, each in [0, 0.002] (default 1e-4,1e-5,1e-6,0; '' for none)"
    )
    parser.add_argument(
        "--shapes", type=lambda s: [v.strip() for v in s.split(",") if v.strip()], default=list(DEFAULT_SHAPES), help=f"other tasks, comma-separated (default {','.join(DEFAULT_SHAPES)}; '' for none)"
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the Markdown table to this file")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from gddpg.rl.trainer import load_agent

    # a ValueError here is bad input: gddpg.cli prints it as one line and exits 2
    if args.episodes < 1:  # before loading the checkpoint: fail fast
        raise ValueError(f"--episodes must be an integer >= 1; got {args.episodes}")
    loaded = load_agent(args.checkpoint)
    rows = adaptability_table(loaded, args.episodes, args.seed, args.offsets, args.clearances, args.shapes, progress=not args.no_progress)
    info = loaded[2]
    text = format_markdown(rows, f"Adaptability of {info['algo']} after {info['counters']['rollout']} rollouts on {info['task']} ({args.checkpoint})")
    print(text, end="")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
        print(f"wrote {args.out}")
    return 0
