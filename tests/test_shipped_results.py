"""The shipped full-torque tables are what today's analysis makes of the shipped logs.

``results/paper-figures.sh`` (tables only) reruns every ``gddpg plot --figure table1`` of
``results/lego-2x2-paper/``, ``results/ujoint-paper/`` and ``results/lego-2x2-torque0.05/`` on a copy of them;
each table must come out byte-identical to the one shipped. A change to the analysis that moves a shipped number
fails here until the tables (and the READMEs quoting them) are redrawn.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DIRS = ("lego-2x2-paper", "ujoint-paper", "lego-2x2-torque0.05")


def test_paper_figures_script_reproduces_every_shipped_table(tmp_path):
    for name in DIRS:
        shutil.copytree(ROOT / "results" / name, tmp_path / "results" / name, ignore=shutil.ignore_patterns("*.png"))
    shutil.copy(ROOT / "results" / "paper-figures.sh", tmp_path / "results")
    shipped = {
        p.relative_to(tmp_path): p.read_bytes() for p in (tmp_path / "results").rglob("*.md") if p.name != "README.md"
    }
    for p in shipped:
        (tmp_path / p).unlink()  # every table must be written anew
    env = {**os.environ, "PY": sys.executable, "TABLES_ONLY": "1", "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        ["bash", "results/paper-figures.sh"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert len(shipped) >= 10 and not list((tmp_path / "results").rglob("*.png"))
    for path, text in shipped.items():
        assert (tmp_path / path).is_file(), f"{path} is shipped but results/paper-figures.sh does not write it"
        assert (tmp_path / path).read_bytes() == text, (
            f"{path}: the shipped table differs from what its logs give today"
        )
