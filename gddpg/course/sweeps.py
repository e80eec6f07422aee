"""Sweep plumbing shared by notebooks 04 and 05: where a sweep lives, its settings, the command, a tiny fast-mode
sweep."""

from __future__ import annotations

import dataclasses
import json
import tempfile
from pathlib import Path
from typing import Any

from gddpg.course import repo_root

# fast mode only: smaller runs under unchanged labels (N_trajopt = 1, 2 samples per supervisor stage, N_ddpg = 2)
TINY_GUIDED = dict(n_ddpg=2, trajopt_samples=2, n_trajopt=1, hidden_sizes=(64, 64), batch_size=32)
TINY_OTHER = dict(hidden_sizes=(64, 64), batch_size=32, learning_starts=40)
# the shipped Table I measurement, used where a shipped sweep has no sweep.json
FULL_SETTINGS = {
    "env_options": {"torque_scale": 0.01},
    "seeds": [0, 1, 2],
    "rollouts": 600,
    "eval_every": 20,
    "eval_episodes": 10,
}
FAST_SETTINGS = {"env_options": {"horizon": 20}, "seeds": [0], "rollouts": 8, "eval_every": 2, "eval_episodes": 1}


@dataclasses.dataclass
class Sweep:
    """One sweep directory: where it is, its settings (recorded ones win), the manifest, and the command that makes
    it."""

    task: str
    labels: list[str]
    out: Path
    settings: dict[str, Any]
    recorded: dict[str, Any]

    @property
    def shown(self) -> Path:
        """``out`` relative to the repository root when inside it (the command runs from the root)."""
        root = repo_root()
        return self.out.relative_to(root) if self.out.is_relative_to(root) else self.out

    @property
    def command(self) -> str:
        s = self.settings
        return (
            f"python -m gddpg sweep --algos {','.join(self.labels)} --task {self.task} --seeds "
            f"{','.join(map(str, s['seeds']))} --rollouts {s['rollouts']} "
            + "".join(f"--env {k}={v} " for k, v in s["env_options"].items())
            + f"--eval-every {s['eval_every']} --eval-episodes {s['eval_episodes']} --out {self.shown}"
        )

    def describe(self) -> str:
        lines = []
        if not self.recorded and self.out.is_relative_to(repo_root()):
            lines.append(
                f"{self.task}: shipped sweep {self.shown}"
                if self.out.is_dir()
                else f"{self.task}: {self.shown} is missing (set RERUN = True to train it)"
            )
        if self.recorded:
            lines.append(
                f"{self.task}: shipped sweep {self.shown}, machine {self.recorded.get('platform')}, "
                f"{self.recorded.get('cpu_count')} CPUs"
            )
            lines += [
                f"  recorded command: {cmd}" for cmd in self.recorded.get("commands", [self.recorded.get("command")])
            ]
        lines.append(f"  {self.task}, from a shell: {self.command}")
        return "\n".join(lines)


# The shipped sweep each task's notebooks read: the gentle regime's (torque_scale=0.01), the one whose full
# Table I and figures exist (results/README.md; the paper's regime has its own, partial, directories).
SHIPPED = {"lego-2x2": "lego-2x2-gentle", "ujoint": "ujoint-gentle"}


def sweep(task: str, labels: list[str], fast: bool, tmp: Path | None = None) -> Sweep:
    """The shipped sweep ``results/<SHIPPED[task]>`` (settings from its sweep.json), or in fast mode a tiny one under
    ``tmp``."""
    if fast:
        out = (tmp or Path(tempfile.mkdtemp(prefix="gddpg_course_"))) / task
        return Sweep(task, labels, out, {"task": task, **FAST_SETTINGS}, {})
    out = repo_root() / "results" / SHIPPED.get(task, task)
    manifest = out / "sweep.json"
    recorded = json.loads(manifest.read_text()) if manifest.is_file() else {}
    settings = {"task": task, **FULL_SETTINGS}
    settings.update(
        {k: recorded[k] for k in settings if k in recorded}
    )  # a rerun must match the shipped sweep to resume it
    return Sweep(task, labels, out, settings, recorded)


def shrink(spec: Any) -> Any:
    """A run spec with the tiny fast-mode config, under its unchanged label."""
    return dataclasses.replace(
        spec, overrides={**spec.overrides, **(TINY_GUIDED if spec.algo == "guided-ddpg" else TINY_OTHER)}
    )


def train(sweeps: list[Sweep], tiny: bool, command: str) -> list[Any]:
    """Train whatever the sweeps still lack (finished runs skipped, interrupted ones resumed), all in one run_sweep
    call."""
    from gddpg.experiments.sweep import plan, run_sweep
    from gddpg.experiments.sweep_monitor import format_summary

    specs = []
    for sw in sweeps:
        s = sw.settings
        specs += plan(
            sw.labels,
            s["seeds"],
            sw.task,
            s["rollouts"],
            sw.out,
            s["env_options"],
            s["eval_every"],
            s["eval_episodes"],
            checkpoint_every=0 if tiny else 25,
        )
    specs = [shrink(sp) for sp in specs] if tiny else specs
    results = run_sweep(specs, workers=2 if tiny else None, report_every=1e9 if tiny else 300, command=command)
    if not all(r.status in ("done", "skipped") for r in results):
        raise RuntimeError("some sweep runs failed:\n" + format_summary(results))
    return results


def list_runs(runs: dict[str, list[Path]], prefix: str = "") -> None:
    """Print each label's seeds and the rollouts each has logged (``prefix``, e.g. the task, first)."""
    from gddpg.experiments.runs import read_rows

    for label, dirs in runs.items():
        logged = [int(rows[-1]["rollout"]) if rows else 0 for rows in map(read_rows, dirs)]
        print(f"{prefix}{label:28s} seeds {', '.join(d.name for d in dirs):24s} rollouts logged {logged}")


def draw(runs: dict[str, list[Path]], figure: str, ax: Any, task: str, report: bool = True, **kwargs: Any) -> None:
    """One of the paper's figures (:func:`gddpg.experiments.plots.plot_figure`) from ``runs`` on ``ax``; missing curves
    are listed, never made up."""
    import warnings

    from gddpg.experiments.plots import figure_runs, plot_figure

    chosen, names, missing = figure_runs(runs, figure)
    if missing and report:
        print(f"{figure}: no runs for {', '.join(missing)}")
    if not chosen:
        ax.set_axis_off()
        ax.text(0.5, 0.5, f"{figure}: no runs", ha="center")
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing curves were listed above
        plot_figure(runs, figure, ax=ax, task=task, **kwargs)
