"""Build the documentation site offline: ``python docs/build.py`` (``make docs``), written to ``build/site/``.

Steps, each from the repository's own sources, nothing downloaded:

1. stage ``docs/`` into ``build/docs-src/`` (the Sphinx source tree);
2. execute every notebook in ``notebooks/`` (a glob, so any notebook there is a course page) in a fresh
   kernel with ``FAST=1 GDDPG_SOLUTIONS=1``, as ``make test`` runs them, and stamp each page as fast mode;
3. copy the shipped figures of ``results/`` beside the results pages;
4. record the meshcat replays the results pages embed, from the shipped policies;
5. write the CLI reference from the argument parsers of ``gddpg.cli``;
6. copy MathJax from the ``jupyter-server-mathjax`` package (pinned in environment.txt), so equations
   typeset offline;
7. ``sphinx-build`` (myst-nb renders the executed notebooks; autodoc the API pages).

Options: ``--notebooks GLOB`` executes a subset (the browser test builds one notebook); ``--out DIR``.
Exit status: 0 built, 1 a step failed (a notebook's error names the notebook and cell), 2 bad input.
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
NOTEBOOK_ENV = {"FAST": "1", "GDDPG_SOLUTIONS": "1"}
FAST_BANNER = (
    "```{admonition} Executed in fast mode\n"
    ":class: warning\n\n"
    "This page was executed when the site was built, with `FAST=1 GDDPG_SOLUTIONS=1` (as `make test` runs the course): "
    "every training budget is shrunk and the exercises use the reference solutions. Figures drawn in fast mode are "
    'stamped "FAST mode: budgets shrunk, not a result". The measured figures are on the [results pages](../results/index.md). '
    "To run it yourself: `make course`.\n"
    "```\n"
)


# ---------------------------------------------------------------- notebooks
def _execute(args: tuple[str, str, int]) -> tuple[str, float, str | None]:
    """Execute one notebook into ``out`` (a worker process, so two kernels run side by side)."""
    src, out, timeout = args
    import nbformat

    os.environ.update(NOTEBOOK_ENV)
    sys.path.insert(0, str(ROOT))
    from gddpg.course.export import execute

    start = time.perf_counter()
    try:
        nb = execute(src, timeout=timeout)
    except Exception as e:  # a failing cell: report which notebook, keep building the others to list every failure
        return src, time.perf_counter() - start, f"{type(e).__name__}: {str(e)[-1500:]}"
    nb.metadata.pop("widgets", None)  # widget state needs the widget manager from a CDN; the notebooks print a static form
    nb.cells.insert(0, nbformat.v4.new_markdown_cell(FAST_BANNER))
    nbformat.write(nb, out)
    return src, time.perf_counter() - start, None


def execute_notebooks(pattern: str, dest: Path, workers: int, timeout: int) -> list[str]:
    """Execute ``notebooks/PATTERN`` into ``dest``; returns the notebook names, raises RuntimeError listing failures."""
    notebooks = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb") if fnmatch.fnmatch(p.name, pattern))
    if not notebooks:
        raise ValueError(f"--notebooks {pattern!r} matches no notebook in notebooks/")
    dest.mkdir(parents=True, exist_ok=True)
    jobs = [(str(p), str(dest / p.name), timeout) for p in notebooks]
    failures = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for src, seconds, error in pool.map(_execute, jobs):
            print(f"  executed {Path(src).name} in {seconds:.0f} s" + (f": FAILED {error}" if error else ""), flush=True)
            if error:
                failures.append(f"{Path(src).name}: {error}")
    if failures:
        raise RuntimeError("notebooks failed:\n" + "\n".join(failures))
    return [p.stem for p in notebooks]


def course_list(course: Path, names: list[str]) -> str:
    """Markdown list of the executed notebooks: each one's first heading and the paragraph after it."""
    import nbformat

    lines = ["| notebook | what it teaches |", "|---|---|"]
    for name in names:
        nb = nbformat.read(course / f"{name}.ipynb", as_version=4)
        text = "\n".join("".join(c.source) for c in nb.cells[1:] if c.cell_type == "markdown").strip()
        title = next((ln.lstrip("# ").strip() for ln in text.splitlines() if ln.startswith("#")), name)
        body = text.split("\n\n")
        first = next((para for para in body if para.strip() and not para.lstrip().startswith("#")), "")
        first = " ".join(first.split())
        first = first if len(first) <= 300 else first[:297].rsplit(" ", 1)[0] + " ..."
        lines.append(f"| [{title}]({name}.ipynb) | {first.replace('|', '/')} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- figures, MathJax
def copy_shipped(dest: Path) -> int:
    """Copy every figure and Markdown table/README under results/ to ``dest`` with the same relative path; returns the count."""
    n = 0
    for png in sorted([*(ROOT / "results").rglob("*.png"), *(ROOT / "results").rglob("*.md")]):
        target = dest / png.relative_to(ROOT / "results")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(png, target)
        n += 1
    return n


def copy_mathjax(dest: Path) -> Path:
    """MathJax 2 from the jupyter-server-mathjax package (else Debian's libjs-mathjax) into ``dest``."""
    try:
        import jupyter_server_mathjax

        src = Path(jupyter_server_mathjax.__file__).parent / "static"
    except ImportError:
        src = None
    if src is None or not (src / "MathJax.js").is_file():
        sys.path.insert(0, str(ROOT))
        from gddpg.course.export import local_mathjax

        found = local_mathjax()
        if found is None:
            raise RuntimeError("no local MathJax: pip install -r environment.txt (jupyter-server-mathjax), or apt-get install libjs-mathjax")
        src = found.parent
    shutil.copytree(src, dest, dirs_exist_ok=True, ignore=shutil.ignore_patterns("test", "unpacked", "docs", "*.md"))
    return src


# ---------------------------------------------------------------- CLI reference
def cli_reference() -> str:
    """Markdown of every command's ``--help``, built by the same parsers ``gddpg.cli.main`` builds."""
    import argparse as ap
    import importlib

    sys.path.insert(0, str(ROOT))
    from gddpg import cli

    os.environ.setdefault("COLUMNS", "100")
    lines = [
        "# CLI reference",
        "",
        "Generated at build time from the argument parsers of `gddpg.cli` (each command module's `add_arguments`), so it",
        "cannot drift from the code. Run any command with `--help` for the same text. Every command exits 0 when done,",
        "2 on bad input (one line naming the option and what it allows), 1 when a run fails; `--debug` shows the traceback.",
        "",
        "```text",
        "python -m gddpg COMMAND [options]      (also installed as `gddpg`)",
        "```",
        "",
        "| command | what it does |",
        "|---|---|",
    ]
    lines += [f"| [`{name}`](#gddpg-{name}) | {help_.replace('|', '/')} |" for name, (_, help_) in sorted(cli.COMMANDS.items())]
    for name, (module_name, help_) in sorted(cli.COMMANDS.items()):
        module = importlib.import_module(module_name)
        parser = ap.ArgumentParser(prog=f"gddpg {name}", description=help_)
        parser.add_argument("--debug", action="store_true", help="print the traceback of an error instead of one line")
        module.add_arguments(parser)
        lines += ["", f"(gddpg-{name})=", f"## gddpg {name}", "", help_, "", "```text", parser.format_help().rstrip(), "```"]
        if name == "bench":  # each benchmark's own parser, built as gddpg.benchmarks.run builds it
            from gddpg import benchmarks

            for bench, bench_help in sorted(benchmarks.BENCHMARKS.items()):
                sub = ap.ArgumentParser(prog=f"gddpg bench {bench}", description=bench_help)
                importlib.import_module(f"gddpg.benchmarks.{bench}").add_arguments(sub)
                lines += ["", f"### gddpg bench {bench}", "", "```text", sub.format_help().rstrip(), "```"]
    return "\n".join(lines) + "\n"


def supervisor_figure(out: Path) -> Path:
    """The supervisor's seated fraction per sub-iteration inside guided-DDPG, from the shipped guided-3000 logs."""
    import matplotlib

    matplotlib.use("Agg")
    sys.path.insert(0, str(ROOT))
    from gddpg.experiments.plots import plot_learning_curves

    runs = sorted((ROOT / "results/lego-2x2-paper/guided-3000").glob("guided-ddpg*/seed*"))
    ax = plot_learning_curves({"guided-DDPG's supervisor": runs}, metric="trajopt_success", threshold=None)
    ax.set_title("The semi-supervisor inside guided-DDPG: fraction of its samples seated (lego-2x2, full torque)")
    ax.set_ylabel("samples seated")
    out.parent.mkdir(parents=True, exist_ok=True)
    ax.figure.savefig(out, dpi=120, bbox_inches="tight")
    return out


def defaults_table() -> str:
    """Markdown table of guided-DDPG's config defaults, read from the dataclass (the paper regime's page includes it)."""
    import dataclasses

    sys.path.insert(0, str(ROOT))
    from gddpg.guided import GuidedDDPGConfig

    rows = ["| option | default | `train` flag |", "|---|---|---|"]
    for f in dataclasses.fields(GuidedDDPGConfig):
        value = f.default if f.default is not dataclasses.MISSING else (f.default_factory() if f.default_factory is not dataclasses.MISSING else "")
        rows.append(f"| `{f.name}` | `{value!r}` | `--{f.name.replace('_', '-')}` |")
    return "\n".join(rows) + "\n"


# ---------------------------------------------------------------- replays
def record_replays(dest: Path) -> list[str]:
    """Record the replays the results pages embed (guided-DDPG seating, DDPG at full torque, the robust policy at 4 mm)."""
    import numpy as np

    sys.path.insert(0, str(ROOT))
    import gddpg
    from gddpg.algorithms import load_agent
    from gddpg.experiments.adapt import fixed_condition
    from gddpg.experiments.evaluation import checkpoint_env
    from gddpg.rl.ddpg import DDPG, DDPGConfig
    from gddpg.rl.scaling import Scaling, policy_fn
    from gddpg.sim.env import make_task_env
    from gddpg.viz import record_replay

    dest.mkdir(parents=True, exist_ok=True)
    written = []

    def save(rec, env, name: str) -> None:
        base = env.unwrapped
        path = rec.save_html(dest / f"{name}.html")
        print(f"  replay {name}: seated {base.is_seated()}, depth {base.insertion_depth() * 1e3:.2f} mm, {rec.n_frames} frames -> {path.name}")
        written.append(name)

    # 1. guided-DDPG seating: the shipped best policy of the gentle regime's guided-DDPG run (seed 0)
    agent, scaling, info = load_agent(ROOT / "results/lego-2x2-gentle/adapt_policy.pt")
    env = make_task_env(info["task"], info["env_options"])
    policy = policy_fn(agent, scaling)
    seed = next((s for s in range(20) if _seats(env, policy, s)), 0)
    rec = record_replay(env, policy, seed=seed, title=f"guided-DDPG (shipped policy, {info['counters']['rollout']} rollouts): lego-2x2, 0.1 mm, episode seed {seed}")
    save(rec, env, "guided-ddpg-seating")

    # 2. DDPG at full joint torques: no DDPG policy is shipped, so this is DDPG's first rollout, an untrained
    #    actor (seed 0) with its default exploration noise (OU, sigma 0.2 of the torque limits)
    import torch

    torch.manual_seed(0)  # the networks draw from torch's global generator: seed it, so every build records the same episode
    torch.set_num_threads(1)
    env = gddpg.make_env("lego-2x2", torque_scale=1.0)
    ddpg = DDPG(env.observation_space.shape[0], env.action_space.shape[0], DDPGConfig(), seed=0)
    scaling = Scaling(env.observation_space, env.action_space)

    def explore(obs: np.ndarray) -> np.ndarray:
        return scaling.action(ddpg.act(scaling.obs(obs), deterministic=False))

    explore.reset = ddpg.reset  # type: ignore[attr-defined]
    rec = record_replay(env, explore, seed=0, camera="overview", title="DDPG's first rollout at full joint torques: untrained actor + OU noise sigma 0.2")
    save(rec, env, "ddpg-full-torque")

    # 3. the robust policy (results/adaptability/policy.pt) with the hole moved by about 4 mm, 0.1 mm clearance
    agent, scaling, info = load_agent(ROOT / "results/adaptability/policy.pt")
    env = checkpoint_env("lego-2x2", fixed_condition(info["env_options"], hole_offset=4e-3, clearance=1e-4), scaling)
    far = next(s for s in range(1000) if np.linalg.norm(env.reset(seed=s)[1]["hole_offset"]) >= 3.8e-3)
    rec = record_replay(env, policy_fn(agent, scaling), seed=far, title=f"robust guided-DDPG policy: hole moved by up to 4 mm (episode seed {far}), 0.1 mm clearance")
    save(rec, env, "robust-4mm")
    return written


def _seats(env, policy, seed: int) -> bool:
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
    return bool(info["success"])


# ---------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="docs/build.py", description="build the documentation site offline (make docs)")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "site", help="site folder (default build/site)")
    parser.add_argument("--notebooks", default="*.ipynb", help="glob of the notebooks/ files to execute (default every one)")
    parser.add_argument("--workers", type=int, default=2, help="notebooks executed side by side, >= 1 (default 2)")
    parser.add_argument("--timeout", type=int, default=900, help="seconds per notebook cell, >= 1 (default 900)")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1; got {args.workers}")
    if args.timeout < 1:
        parser.error(f"--timeout must be >= 1; got {args.timeout}")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    start = time.perf_counter()
    src = args.out.with_name(args.out.name + "-src")  # the staged Sphinx sources, beside the site
    shutil.rmtree(src, ignore_errors=True)
    shutil.copytree(DOCS, src, ignore=shutil.ignore_patterns("build.py", "__pycache__"))
    try:
        print("executing notebooks (FAST=1 GDDPG_SOLUTIONS=1) ...", flush=True)
        names = execute_notebooks(args.notebooks, src / "course", args.workers, args.timeout)
        (src / "course" / "_list.md").write_text(course_list(src / "course", names), encoding="utf-8")
        print(f"copied {copy_shipped(src / 'shipped')} figures and tables from results/")
        print(f"drew {supervisor_figure(src / 'shipped' / 'drawn' / 'supervisor_trajopt_success.png').name}")
        print("recording replays ...", flush=True)
        record_replays(src / "_extra" / "replays")
        (src / "reference" / "cli.md").write_text(cli_reference(), encoding="utf-8")
        (src / "settings" / "_defaults.md").write_text(defaults_table(), encoding="utf-8")
        print(f"MathJax from {copy_mathjax(src / '_static' / 'mathjax')}")
    except ValueError as e:
        print(f"docs/build.py: error: {e}", file=sys.stderr)
        return 2
    except Exception as e:
        print(f"docs/build.py: error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-j", "1", str(src), str(args.out)]
    print("sphinx-build ...", flush=True)
    if subprocess.run(cmd, env=env).returncode != 0:
        print("docs/build.py: error: sphinx-build failed (see above)", file=sys.stderr)
        return 1
    print(f"built {args.out / 'index.html'} in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
