"""A sweep's runs on disk: which run directories a sweep or a run set holds, and the rows of each run's log.

The sweep layout is ``RUNS_DIR/<label dir>/seed<k>/progress.csv`` (:func:`find_runs`; a label's directory name is
:func:`label_dirname`), or a run set: a ``runs.json`` that names each label's seed directories when a figure's runs
come from several sweeps (:func:`load_runs`). Labels are listed in :data:`KNOWN_ORDER`, seeds by number.
:func:`read_rows` reads one run's ``progress.csv`` (strictly, through :func:`gddpg.runlog.read_log`) as
:mod:`gddpg.experiments.analysis` measures it.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

# the order labels are listed in (the paper's algorithms first, then the Fig. 5 variants, then the baselines)
KNOWN_ORDER = [
    "guided-ddpg",
    "ddpg",
    "no-critic-guidance",
    "no-actor-guidance",
    "ddpg-supervision-in-replay",
    "ddpg-schedule",
    "td3",
    "sac",
]


def read_rows(run_dir: str | Path) -> list[dict[str, str]]:
    """The rows of ``run_dir/progress.csv`` as strings by column ([] when the file is missing).

    A file that is not UTF-8 CSV, has a row of the wrong width, or holds no rows is a ValueError naming it
    (:func:`gddpg.runlog.read_log`).

    Args:
        run_dir: a run directory (one seed of one label).
    """
    from gddpg.runlog import read_log

    path = Path(run_dir) / "progress.csv"
    if not path.exists():
        return []
    header, rows = read_log(path)  # a damaged file is a ValueError naming it
    return [dict(zip(header, r, strict=True)) for r in rows]


def _label_key(label: str) -> tuple[int, str]:
    base = label.split(":", 1)[0]
    return (KNOWN_ORDER.index(base) if base in KNOWN_ORDER else len(KNOWN_ORDER), label)


def _seed_key(path: Path) -> tuple[int, str]:
    m = re.fullmatch(r"seed(\d+)", path.name)
    return (int(m.group(1)) if m else 1 << 30, path.name)


def label_dirname(label: str) -> str:
    """The directory a sweep label's runs live in: the label with ``:`` (which Windows forbids in file names) written
    ``@``.

    ``guided-ddpg:c=10`` -> ``guided-ddpg@c=10``; labels cannot contain ``@``, so :func:`dirname_label` inverts it.
    """
    return label.replace(":", "@")


def dirname_label(name: str) -> str:
    """The sweep label of a directory written by :func:`label_dirname` (a ``:`` in older sweeps' names is kept)."""
    return name.replace("@", ":")


def find_runs(runs_dir: str | Path) -> dict[str, list[Path]]:
    """Label -> run directories (seed order) of a sweep: every ``runs_dir/<label dir>/seed<k>/`` holding a
    ``progress.csv``.

    A run set (a ``.json`` file, or a directory holding ``runs.json``) gives
    the runs it names instead: see :func:`load_runs`.

    Args:
        runs_dir: the sweep's output directory (``python -m gddpg sweep --out``), or a run set.
    """
    return load_runs(runs_dir)[0]


RUN_SET_FILE = "runs.json"


def load_runs(path: str | Path) -> tuple[dict[str, list[Path]], dict]:
    """(label -> run directories, settings) of a sweep directory or of a run set.

    A sweep directory is read as :func:`find_runs` describes; its settings
    are its ``sweep.json`` ({} without one). A run set is a JSON file (or a
    directory holding ``runs.json``) for a figure or table whose runs come
    from several sweeps, without copying or linking them::

        {"about": "what the set is for",
         "task": "lego-2x2", "env_options": {}, "rollouts": 3000,
         "runs": {"guided-ddpg": ["../guided-norm/guided-ddpg@normalize_critic_action=true/seed0", ...],
                  "ddpg": [...]}}

    Each label's directories are relative to the file's own directory and
    are kept in the order listed (their seeds may come from different
    sweeps); labels are ordered as in a sweep. The keys besides ``runs``
    (all optional) are its settings, read as a ``sweep.json``'s: ``task``
    and ``env_options`` title the figures, ``rollouts`` is the default budget.

    Args:
        path: a sweep's output directory, a run set file, or a directory holding ``runs.json``.

    Raises:
        ValueError: for a run set that is not such a JSON object, or that names a directory without a ``progress.csv``.
    """
    root = Path(path)
    if root.is_dir() and not (root / RUN_SET_FILE).is_file():
        found: dict[str, list[Path]] = {}
        for label_dir in root.iterdir():
            seeds = (
                sorted((d for d in label_dir.glob("seed*") if (d / "progress.csv").is_file()), key=_seed_key)
                if label_dir.is_dir()
                else []
            )
            if seeds:
                found[dirname_label(label_dir.name)] = seeds
        sweep_json = root / "sweep.json"
        settings = json.loads(sweep_json.read_text()) if sweep_json.is_file() else {}
        return dict(sorted(found.items(), key=lambda kv: _label_key(kv[0]))), settings
    file = root / RUN_SET_FILE if root.is_dir() else root
    if not file.is_file():
        return {}, {}
    try:
        spec = json.loads(file.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"run set {str(file)!r} is not valid JSON ({e})") from e
    runs = spec.get("runs") if isinstance(spec, dict) else None
    if (
        not isinstance(runs, dict)
        or not runs
        or not all(isinstance(v, list) and v and all(isinstance(d, str) for d in v) for v in runs.values())
    ):
        raise ValueError(
            f'run set {str(file)!r} needs "runs": {{label: [run directory, ...]}}, each label with at '
            "least one directory (relative to the file)"
        )
    out: dict[str, list[Path]] = {}
    for label, dirs in runs.items():
        out[label] = [Path(os.path.normpath(file.parent / d)) for d in dirs]
        lacking = [d for d, full in zip(dirs, out[label]) if not (full / "progress.csv").is_file()]
        if lacking:
            raise ValueError(
                f"run set {str(file)!r}: {label!r} names {', '.join(map(repr, lacking))}, which hold no "
                f"progress.csv (paths are relative to {str(file.parent)!r})"
            )
    settings = {k: v for k, v in spec.items() if k != "runs"}
    return dict(sorted(out.items(), key=lambda kv: _label_key(kv[0]))), settings
