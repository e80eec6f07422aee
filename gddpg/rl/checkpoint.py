"""Checkpoint files: written atomically, read strictly, and exported as a policy alone.

A checkpoint is the dict :meth:`gddpg.rl.trainer.Trainer.state_dict` returns,
written with ``torch.save`` (:func:`atomic_save`: a kill never leaves a partial
file, a full disk leaves the previous file as it was). :func:`load_checkpoint`
refuses a file that is empty, truncated, corrupted or of another format with a
ValueError naming it. :func:`export_policy` keeps only what loading an agent
needs (:data:`POLICY_SECTIONS`). This module names no algorithm: finding a
checkpoint's agent by its ``algo`` is :mod:`gddpg.algorithms`' job.
"""

from __future__ import annotations

import errno
import os
import zipfile
from pathlib import Path
from typing import Any

import torch

CHECKPOINT_FORMAT = 1
# the sections of a checkpoint that loading an agent reads; the rest (replay buffer, generators, a trainer's own) only
# resumes training
POLICY_SECTIONS = (
    "format",
    "algo",
    "task",
    "env_options",
    "config",
    "train_config",
    "obs_dim",
    "act_dim",
    "agent",
    "counters",
    "interrupted",
    "init_from",
)


class _Sink:
    """A file for ``torch.save`` that remembers the OSError of a failed write (torch reports it as a RuntimeError
    without its errno)."""

    def __init__(self, f: Any):
        self.f, self.error = f, None

    def write(self, data: Any) -> int:
        try:
            return self.f.write(data)
        except OSError as e:
            self.error = e
            raise

    def flush(self) -> None:
        self.f.flush()


def write_error(e: OSError, path: Path) -> OSError:
    """An OSError naming ``path``, the cause and its errno name (``No space left on device (ENOSPC)``), and that the
    file there is kept."""
    cause = f"{os.strerror(e.errno)} ({errno.errorcode.get(e.errno, e.errno)})" if e.errno else str(e)
    kept = f"; the previous {path.name} there is kept" if path.exists() else ""
    return OSError(e.errno, f"cannot write {path}: {cause}{kept}")


def atomic_save(obj: Any, path: str | os.PathLike) -> Path:
    """``torch.save`` to a temporary file beside ``path``, then rename it over ``path``: a kill never leaves a partial
    file.

    A failed write (a full disk) is an OSError naming ``path`` and the cause (:func:`write_error`); the file at
    ``path`` is left as it was.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    sink = None
    try:
        with open(tmp, "wb") as f:
            sink = _Sink(f)
            torch.save(obj, sink)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        raise write_error(e, path) from e
    except RuntimeError as e:
        if sink is None or sink.error is None:
            raise
        raise write_error(sink.error, path) from e
    finally:
        tmp.unlink(missing_ok=True)
    return path


def checkpoint_file(path: str | os.PathLike) -> Path:
    """The checkpoint file ``path`` names: itself, or ``checkpoint.pt`` in the run directory it is (ValueError if
    there is none)."""
    p = Path(path)
    if p.is_dir():
        p = p / "checkpoint.pt"
    if not p.is_file():
        raise ValueError(
            f"checkpoint must be a checkpoint file or a run directory holding checkpoint.pt; got {str(path)!r}"
        )
    return p


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a checkpoint written by :meth:`gddpg.rl.trainer.Trainer.save` (a file or a run directory). Only load
    files you trust."""
    file = checkpoint_file(path)
    if file.stat().st_size == 0:
        raise ValueError(
            f"checkpoint {str(file)!r} is empty (0 bytes): it is not a gddpg checkpoint; "
            "use a checkpoint.pt or best.pt that `gddpg train` wrote"
        )
    try:
        if zipfile.is_zipfile(file):  # torch's format: every record carries a CRC32, which torch.load does not check
            with zipfile.ZipFile(file) as z:
                bad = z.testzip()
            if bad is not None:
                raise ValueError(f"record {bad} fails its CRC check")
        state = torch.load(file, map_location="cpu", weights_only=False)
    except Exception as e:  # truncated, text, flipped bytes: torch, pickle and zipfile raise anything
        reason = str(e).strip().splitlines()[0].split(". ")[0][:160] if str(e).strip() else "no message"
        raise ValueError(
            f"checkpoint {str(file)!r} cannot be read ({type(e).__name__}: {reason}): "
            "it is truncated, corrupted or not a checkpoint; use a checkpoint.pt or best.pt that `gddpg train` wrote"
        ) from e
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"checkpoint {str(file)!r} is not a gddpg checkpoint of format {CHECKPOINT_FORMAT}")
    missing = [
        k
        for k in ("algo", "task", "env_options", "config", "train_config", "obs_dim", "act_dim", "agent", "counters")
        if k not in state
    ]
    if missing:
        raise ValueError(
            f"checkpoint {str(file)!r} lacks {', '.join(missing)}: it is damaged or not written by `gddpg train`"
        )
    return state


def check_algorithm(state: dict[str, Any], algo: str, path: str | os.PathLike) -> None:
    """ValueError unless checkpoint ``state`` (read from ``path``) is a run of algorithm ``algo``.

    Args:
        state: a checkpoint, as :func:`load_checkpoint` returns it.
        algo: the algorithm the caller's run has.
        path: where ``state`` was read from (the message names it).
    """
    if state["algo"] != algo:
        raise ValueError(
            f"checkpoint {str(path)!r} is a {state['algo']} run; this run's algo is {algo!r} (they must match)"
        )


def export_policy(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Write a copy of checkpoint ``src`` with only what loading its agent reads (:data:`POLICY_SECTIONS`; MBs
    instead of tens of MBs).

    The copy loads with :func:`gddpg.algorithms.load_agent` (``gddpg evaluate``,
    ``replay``, ``adapt``) but cannot resume training.

    Args:
        src: a checkpoint file or a run directory holding checkpoint.pt (e.g. ``RUN/best.pt``).
        dst: the file to write.
    """
    state = load_checkpoint(src)
    keep = {k: v for k, v in state.items() if k in POLICY_SECTIONS}
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    atomic_save({**keep, "policy_only": True}, dst)
    return dst
