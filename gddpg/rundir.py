"""One writer per run directory: an exclusive OS lock on it, and the temporary files a killed writer left there.

``gddpg train``, ``gddpg sweep`` and ``gddpg adapt`` (and :meth:`gddpg.rl.trainer.Trainer.train`)
hold :func:`hold` on their output while they write it. The lock is ``flock`` on
``DIR/.lock``: the kernel releases it when the holder exits, however it exits
(SIGKILL included), so a dead run never blocks its own ``--resume``. The file
names the holder's pid and command while it is held and is removed on release.
A second process asking for the same directory gets :class:`RunDirBusy`, a
ValueError (bad input: exit 2) naming the holder.

The lock is re-entrant within a process (a command that holds it may build and
train a :class:`~gddpg.rl.trainer.Trainer`, which asks for it again). On first
taking it, the temporary files ``.NAME.PID.tmp`` of atomic writes
(:func:`gddpg.rl.checkpoint.atomic_save`) whose process is gone are deleted: they
are what a writer killed mid-write leaves, and nobody else writes there.

Imports of gddpg: none.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import sys
import time
from collections.abc import Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: no flock; the directory is not locked there (the checks of the log still hold)
    fcntl = None

LOCK_NAME = ".lock"
TMP_FILE = re.compile(r"\..+\.(\d+)\.tmp")  # atomic_save's ".checkpoint.pt.1234.tmp"

# resolved lock file -> [open file descriptor, depth]: the locks this process holds
_held: dict[Path, list[int]] = {}


class RunDirBusy(ValueError):
    """Another process holds the lock on a run directory; ``pid`` and ``holder`` say which (None / "" when it could not
    be read)."""

    def __init__(self, message: str, pid: int | None, holder: str):
        super().__init__(message)
        self.pid, self.holder = pid, holder


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def remove_orphans(directory: str | os.PathLike) -> list[Path]:
    """Delete the ``.NAME.PID.tmp`` files in ``directory`` whose process PID is no longer running; returns them.

    Args:
        directory: a run directory (its lock should be held, so that no live writer of ours is cut off).
    """
    removed = []
    d = Path(directory)
    if not d.is_dir():
        return removed
    for p in d.iterdir():
        m = TMP_FILE.fullmatch(p.name)
        if m and p.is_file() and int(m.group(1)) != os.getpid() and not _pid_alive(int(m.group(1))):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                removed.append(p)
    return removed


def _describe(path: Path) -> tuple[int | None, str]:
    try:
        text = path.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return None, ""
    pid, _, command = text.partition(" ")
    return (int(pid) if pid.isdigit() else None), command


def _acquire(directory: Path, option: str, name: str, shown: Path) -> tuple[Path, int]:
    """Open and flock ``directory/name`` (creating both as needed); the lock file's resolved path and descriptor."""
    while True:
        directory.mkdir(parents=True, exist_ok=True)
        path = directory.resolve() / name
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is None:
            return path, fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            os.close(fd)
            if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            pid, command = _describe(path)
            for _ in range(20):  # the holder writes its pid just after taking the lock
                if pid is not None:
                    break
                time.sleep(0.025)
                pid, command = _describe(path)
            who = f"pid {pid}" if pid is not None else "a process whose pid could not be read"
            raise RunDirBusy(
                f"{option} {str(shown)!r} is being written by another process "
                f"({who}{': ' + command if command else ''}); "
                "one process writes a run directory at a time: wait for it to end (or stop it), or give "
                "another directory",
                pid,
                command,
            ) from None
        try:  # the holder before us may have removed the file after we opened it: lock the one at the path now
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                return path, fd
        except FileNotFoundError:
            pass
        os.close(fd)


def _command() -> str:
    argv = list(sys.argv)
    if argv and argv[0].endswith("__main__.py"):
        argv[0] = "gddpg"
    return " ".join(argv)[:300]


@contextlib.contextmanager
def hold(directory: str | os.PathLike, option: str = "--out", file: str | None = None) -> Iterator[Path]:
    """Hold the exclusive lock on ``directory`` (created if missing) for the ``with`` block; yields the lock file.

    Args:
        directory: the run (or sweep) directory.
        option: how the error names the directory (``--out``, ``run directory``).
        file: lock only this one output file in ``directory`` (``gddpg adapt --out``'s table), by ``.FILE.lock``.

    Raises:
        RunDirBusy: another process holds it (the message names its pid and command).
    """
    d = Path(directory)
    name = LOCK_NAME if file is None else f".{file}.lock"
    key = d.resolve() / name if d.exists() else None
    if key is not None and key in _held:
        _held[key][1] += 1
        try:
            yield key
        finally:
            _held[key][1] -= 1
        return
    path, fd = _acquire(d, option, name, d if file is None else d / file)
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()} {_command()}\n".encode())
    _held[path] = [fd, 1]
    try:
        if file is None:
            remove_orphans(d)
        yield path
    finally:
        _held[path][1] -= 1
        if not _held[path][1]:
            del _held[path]
            with contextlib.suppress(OSError):
                path.unlink()  # no clutter; a process that opened it meanwhile sees another inode and retries
            os.close(fd)


__all__ = ["LOCK_NAME", "RunDirBusy", "hold", "remove_orphans"]
