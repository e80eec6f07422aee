"""The front door a newcomer reads: a short README that names the course command early, and user-facing text
(README, the site's pages, the notebooks' prose, docstrings) that says what is, with no development journal.

Provenance (commits, issues) belongs in each result directory's README and manifest, which are not checked here.
"""

from __future__ import annotations

import ast
import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HASH = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")  # a commit hash: hex, letters and digits
ISSUE = re.compile(r"\bissues? #?\d+", re.IGNORECASE)
README_MAX_LINES = 200
COURSE_COMMAND_BY_LINE = 40


def journal(text: str) -> list[str]:
    """The issue numbers and commit hashes in ``text``."""
    return [m.group() for m in (*ISSUE.finditer(text), *HASH.finditer(text))]


def docstrings(path: Path):
    """(name, docstring) of the module, classes and functions of a Python file."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            doc = ast.get_docstring(node)
            if doc:
                yield getattr(node, "name", path.stem), doc


def test_journal_finds_issue_numbers_and_hashes():
    assert journal("fixed in issue 12 at commit f3f75b5") == ["issue 12", "f3f75b5"]
    assert journal("0.1 mm clearance, 1500 rollouts, seed 0, 4.67x, deadline, torque_scale=0.01") == []


def test_readme_is_short_and_names_the_course_command_early():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (at most {README_MAX_LINES})"
    first = "\n".join(lines[:COURSE_COMMAND_BY_LINE])
    assert "make course" in first or "jupyter lab notebooks" in first, (
        f"no course command in README's first {COURSE_COMMAND_BY_LINE} lines"
    )
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^course:.*\n\t.*jupyter lab notebooks/", makefile, re.MULTILINE), (
        "make course must open jupyter lab on notebooks/"
    )


def test_readme_links_resolve():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if "://" not in target:
            assert (ROOT / target).exists(), f"README links to {target}, which does not exist"


@pytest.mark.parametrize(
    "path", [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))], ids=lambda p: str(p.relative_to(ROOT))
)
def test_no_journal_in_readme_and_site_pages(path):
    assert journal(path.read_text(encoding="utf-8")) == []


def test_no_journal_in_notebook_prose():
    found = {}
    for nb_path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        for cell in json.loads(nb_path.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] == "markdown" and journal("".join(cell["source"])):
                found.setdefault(nb_path.name, []).extend(journal("".join(cell["source"])))
    assert found == {}


def test_no_journal_in_docstrings():
    found = {
        f"{p.relative_to(ROOT)}:{name}": journal(doc)
        for p in sorted((ROOT / "gddpg").rglob("*.py"))
        for name, doc in docstrings(p)
        if journal(doc)
    }
    assert found == {}


def test_gps_package_is_pure_numpy_and_says_so():
    """gddpg.gps imports no simulator (no mujoco, nothing of gddpg.sim) and no torch: NumPy, the standard library,
    itself and gddpg.validation.
    """
    doc = ast.get_docstring(ast.parse((ROOT / "gddpg/gps/__init__.py").read_text(encoding="utf-8")))
    imported = set()
    for path in (ROOT / "gddpg/gps").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                imported |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                imported.add(node.module)
    own = {m for m in imported if m == "gddpg.validation" or m.startswith("gddpg.gps.")}
    outside = {m for m in imported - own if m.split(".")[0] not in (*sys.stdlib_module_names, "numpy")}
    assert outside == set() and "gddpg.gps.trajopt" in own
    assert "numpy" in imported and "pure numpy" in doc.lower()
