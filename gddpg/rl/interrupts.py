"""Stopping a run cleanly: SIGINT and SIGTERM become :class:`Interrupted` at a safe moment, and the replay buffer can
roll back.

:meth:`gddpg.rl.trainer.Trainer.train` holds a :class:`SignalGuard` while it
runs: a signal raises :class:`Interrupted` at once, except while a row is
logged or a checkpoint written (:meth:`SignalGuard.deferred`), after which it
does. The trainer then puts the run back as it was at the end of the last
logged rollout (the buffer by its journal, :class:`JournaledBuffer`), saves
that, and lets :class:`Interrupted` go on; resuming continues exactly.
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from typing import Any

import torch

from gddpg.rl.buffer import ReplayBuffer


class Interrupted(KeyboardInterrupt):
    """Training was stopped by SIGINT (Ctrl-C) or SIGTERM; ``signum`` says which, ``checkpoint`` where it was saved
    (or None)."""

    def __init__(self, signum: int = signal.SIGINT, checkpoint: Path | None = None, rollout: int = 0):
        super().__init__(signal.Signals(signum).name)
        self.signum, self.checkpoint, self.rollout = int(signum), checkpoint, rollout


class JournaledBuffer(ReplayBuffer):
    """A replay buffer that can be put back as it was at the last :meth:`mark` (the rows it overwrote are kept until
    then)."""

    FIELDS = ("obs", "act", "rew", "next_obs", "done")

    def mark(self) -> None:
        self._journal: list[tuple[int, list[torch.Tensor]]] = []
        self._mark = (self.pos, self.size)

    def add(self, *args: Any, **kwargs: Any) -> None:
        if self.size == self.capacity and getattr(self, "_journal", None) is not None:
            self._journal.append((self.pos, [getattr(self, k)[self.pos].clone() for k in self.FIELDS]))
        super().add(*args, **kwargs)

    def rollback(self) -> None:
        for i, rows in reversed(self._journal):
            for k, v in zip(self.FIELDS, rows, strict=True):
                getattr(self, k)[i] = v
        self.pos, self.size = self._mark
        self.mark()


class SignalGuard:
    """While training: SIGINT and SIGTERM raise :class:`Interrupted`, except inside :meth:`deferred` blocks, after
    which they do.

    A handler already set to ignore the signal (a sweep's worker ignores SIGINT) is left alone.
    """

    def __init__(self) -> None:
        self.depth, self.pending, self.previous = 0, None, {}

    def __enter__(self) -> SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(sig) not in (signal.SIG_IGN, None):
                    self.previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, prev in self.previous.items():
            signal.signal(sig, prev)
        self.previous = {}

    def _handler(self, signum: int, frame: Any) -> None:
        if self.depth:
            self.pending = self.pending or signum
        else:
            raise Interrupted(signum)

    def deferred(self):
        """A context manager: a signal inside it waits until it ends (then raises :class:`Interrupted`, unless an
        exception is on its way)."""
        guard = self

        class _Block:
            def __enter__(self):
                guard.depth += 1

            def __exit__(self, *exc: Any) -> None:
                guard.depth -= 1
                if not guard.depth and guard.pending and exc[0] is None:
                    signum, guard.pending = guard.pending, None
                    raise Interrupted(signum)

        return _Block()
