"""A sweep's manifest, ``OUT/sweep.json``: its settings, its command lines, and the machine's numerics (CPU, OpenBLAS
kernel)."""

from __future__ import annotations

import contextlib
import ctypes
import glob
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gddpg.presets import DEFAULT_PRESET

if TYPE_CHECKING:
    from gddpg.experiments.sweep import RunSpec


def write_manifest(specs: list[RunSpec], command: str | None = None) -> dict[str, Any]:
    """Write ``OUT/sweep.json`` for runs sharing one ``out``; refuse to mix settings with an earlier sweep there.

    Args:
        specs: the runs (all with the same ``out``, task, env options and loop settings).
        command: the command line to record (default: ``sys.argv`` joined).

    Raises ValueError if sweep.json records another task, preset, env options, evaluation settings or a larger
    rollout budget (a larger one here extends the runs). Labels and seeds accumulate over invocations.
    """
    import torch

    s = specs[0]
    path = s.out / "sweep.json"
    new = {
        "command": _command_line() if command is None else command,
        "task": s.task,
        "preset": s.train.preset,
        "env_options": json.loads(json.dumps(s.env_options)),
        "algos": list(dict.fromkeys(r.label for r in specs)),
        "seeds": sorted({r.seed for r in specs}),
        "rollouts": s.train.rollouts,
        "eval_every": s.train.eval_every,
        "eval_episodes": s.train.eval_episodes,
        "checkpoint_every": s.train.checkpoint_every,
        "cpu_count": os.cpu_count(),
        "platform": f"{platform.platform()} {platform.machine()}",
        **cpu_numerics(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if path.exists():
        old = json.loads(path.read_text())
        old.setdefault("preset", DEFAULT_PRESET)  # a sweep.json without one ran on the defaults
        differ = [k for k in ("task", "preset", "env_options", "eval_every", "eval_episodes") if old.get(k) != new[k]]
        if differ or new["rollouts"] < old["rollouts"]:
            what = ", ".join(
                f"{k} {old.get(k)!r}" for k in differ + (["rollouts"] if new["rollouts"] < old["rollouts"] else [])
            )
            raise ValueError(
                f"{path} records another sweep ({what}); use another --out, or the same settings (a larger "
                "--rollouts extends the runs)"
            )
        new["algos"] = list(dict.fromkeys(old["algos"] + new["algos"]))
        new["commands"] = list(
            dict.fromkeys(old.get("commands", [old["command"]]) + [new["command"]])
        )  # every invocation that added to it
        new["started"] = old.get("started", new["started"])
        new["seeds"] = sorted(set(old["seeds"]) | set(new["seeds"]))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(new, indent=2) + "\n")
    return new


def cpu_numerics() -> dict[str, str | None]:
    """The machine's CPU model (``cpu``) and the OpenBLAS kernel NumPy runs on it (``blas_core``), None where unknown.

    A seeded run is bit-identical only on the same kernels: OpenBLAS picks its
    kernel for the CPU at load time, and the supervisor's linear algebra rounds
    differently on another one (the guide, "Reproducing the paper's experiments", Reproducibility). Recorded in
    ``sweep.json`` for the machine that ran the sweep command (a Ray worker may differ).
    """
    import numpy as np

    cpu = platform.processor() or None
    with contextlib.suppress(OSError):
        cpu = next(
            (
                line.split(":", 1)[1].strip()
                for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")
            ),
            cpu,
        )
    core = None
    libs = glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "*openblas*"))  # a NumPy wheel's own OpenBLAS
    if libs:
        lib = ctypes.CDLL(libs[0])
        names = (
            "scipy_openblas_get_corename64_",
            "scipy_openblas_get_corename",
            "openblas_get_corename64_",
            "openblas_get_corename",
        )
        getter = next((getattr(lib, n) for n in names if hasattr(lib, n)), None)
        if getter is not None:
            getter.restype = ctypes.c_char_p
            core = getter().decode()
    return {"cpu": cpu, "blas_core": core}


def _command_line() -> str:
    """``sys.argv`` as the user would type it (``python -m gddpg ...`` rather than the path of ``__main__.py``)."""
    argv = list(sys.argv)
    if argv and argv[0].endswith("__main__.py"):
        argv[0] = "python -m gddpg"
    return " ".join(argv)


__all__ = ["cpu_numerics", "write_manifest"]
