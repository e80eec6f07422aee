"""A run's log, ``progress.csv``, as part of its checkpoint's truth: written row by row, read strictly, checked on
resume.

The trainer writes one CSV row per rollout (:class:`RunLog`). Every checkpoint
records the log as it stood (:meth:`RunLog.record`: the number of rows, a
SHA-256 digest of the file's bytes and the rows themselves), so a resume can
tell a log that a kill left a few rows ahead (those rows are dropped, as the
rollouts they describe are not in the checkpoint) from one that was truncated,
deleted, edited or had a row duplicated (:func:`check_log`, which refuses with
:class:`LogDamaged` naming the file and what is wrong). ``gddpg train --resume
--repair-log`` keeps a damaged log aside and rewrites it from the checkpoint's
copy (:func:`repair_log`).

:func:`read_log` is the strict reader every command uses (``plot``, ``train
--resume``): a file that is not UTF-8 CSV, has a row of the wrong width, or
holds no rows is a ValueError naming it.

Imports of gddpg: none.
"""

from __future__ import annotations

import csv
import errno
import hashlib
import io
import os
from pathlib import Path
from typing import Any

LOG_NAME = "progress.csv"


class LogDamaged(ValueError):
    """A ``progress.csv`` that cannot be read, or that does not match the checkpoint a run resumes from
    (bad input: exit 2)."""


def format_row(values: list[str]) -> str:
    """One CSV line as :mod:`csv` writes it (``\\r\\n`` ended), the exact text that goes into the file."""
    buf = io.StringIO()
    csv.writer(buf).writerow(values)
    return buf.getvalue()


def format_value(v: Any) -> str:
    """A row's value as the log writes it: blank for None, 0/1 for booleans, ``repr`` for floats (exact), ``str``
    otherwise."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    return str(v)


def parse_text(text: str, path: str | os.PathLike) -> list[list[str]]:
    """The CSV rows of ``text`` (the contents of ``path``, which the errors name); header first.

    Raises:
        LogDamaged: a NUL byte or broken quoting, a blank line, or a row whose width differs from the header's.
    """
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as e:
        raise LogDamaged(f"{path} is damaged: not readable as CSV ({e})") from None
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(rows[0]):
            raise LogDamaged(f"{path} is damaged: line {i} has {len(row)} fields, its header {len(rows[0])}")
    return rows


def decode(data: bytes, path: str | os.PathLike) -> str:
    """``data`` (the bytes of ``path``) as UTF-8 text; a LogDamaged naming ``path`` and the first bad byte otherwise."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise LogDamaged(
            f"{path} is damaged or not a gddpg log: byte 0x{data[e.start]:02x} at offset {e.start} is not UTF-8 text"
        ) from None


def read_log(path: str | os.PathLike, allow_empty: bool = False) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of a ``progress.csv``, read strictly.

    Args:
        path: the file.
        allow_empty: a file with a header and no rows is fine (otherwise it is damage: the trainer writes the header
            with the first row).

    Raises:
        LogDamaged: undecodable or malformed text, a row of the wrong width, an empty or header-only file; the message
            names ``path``.
        OSError: the file cannot be read (missing, a directory).
    """
    rows = parse_text(decode(Path(path).read_bytes(), path), path)
    if not rows or not rows[0]:
        raise LogDamaged(f"{path} is empty: a gddpg log holds a header and one row per rollout")
    if len(rows) == 1 and not allow_empty:
        raise LogDamaged(
            f"{path} holds only its header and no rows: it is damaged (the header is written with the "
            "first rollout's row)"
        )
    return rows[0], rows[1:]


class RunLog:
    """The lines of one run's ``progress.csv`` as this process wrote (or verified) them.

    Args:
        path: the file (None: a run that keeps nothing on disk).
    """

    def __init__(self, path: Path | None):
        self.path = path
        self.lines: list[str] = []  # header line and row lines, exactly as in the file; [] until the first row

    def load(self, table: tuple[list[str], list[list[str]]] | None) -> None:
        """Take the (header, rows) a resume verified (:func:`check_log`) as this log's lines, and make the file hold
        exactly them."""
        self.lines = [] if table is None else [format_row(table[0])] + [format_row(r) for r in table[1]]
        if self.path is None:
            return
        text = self.text()
        if not text:
            self.path.unlink(missing_ok=True)
        elif not self.path.exists() or self.path.read_bytes() != text.encode():
            tmp = self.path.with_name(
                f".{self.path.name}.{os.getpid()}.tmp"
            )  # a kill while cutting the log leaves the old one
            try:
                with open(tmp, "w", newline="") as f:
                    f.write(text)
                os.replace(tmp, self.path)
            finally:
                tmp.unlink(missing_ok=True)

    def append(self, columns: list[str], values: list[str]) -> None:
        """Write one row (the header ``columns`` first, replacing any file there, when the log has no lines yet).

        Args:
            columns: the header.
            values: the row, as text.

        An OSError (a full disk) names the file; the lines kept are those written whole.
        """
        line = format_row(values)
        new = not self.lines
        if self.path is None:
            self.lines += [format_row(columns), line] if new else [line]
            return
        text = format_row(columns) + line if new else line
        try:
            with open(self.path, "w" if new else "a", newline="") as f:
                f.write(text)
        except OSError as e:  # a full disk: the rows written whole stay, a resume cuts a partial one off
            cause = f"{os.strerror(e.errno)} ({errno.errorcode.get(e.errno, e.errno)})" if e.errno else str(e)
            raise OSError(e.errno, f"cannot write the log {self.path}: {cause}") from e
        self.lines += [format_row(columns), line] if new else [line]

    def text(self) -> str:
        return "".join(self.lines)

    def record(self) -> dict[str, Any]:
        """What a checkpoint records of the log: its file name, row count, SHA-256 of its bytes, and its text."""
        text = self.text()
        return {
            "file": LOG_NAME,
            "rows": max(0, len(self.lines) - 1),
            "sha256": hashlib.sha256(text.encode()).hexdigest(),
            "text": text,
        }


def _rollout(row: list[str], header: list[str]) -> int | None:
    i = header.index("rollout") if "rollout" in header else 0
    return int(row[i]) if i < len(row) and row[i].isdigit() else None


def _span(rollouts: list[int]) -> str:
    return "none" if not rollouts else f"{rollouts[0]}" if len(rollouts) == 1 else f"{rollouts[0]}-{rollouts[-1]}"


def _diagnose(disk: list[list[str]], kept: list[list[str]], header: list[str]) -> str:
    """What differs between the log on disk and the checkpoint's rows (both without header): missing, duplicated or
    changed rows."""
    seen: dict[int, int] = {}
    for i, row in enumerate(disk):
        r = _rollout(row, header)
        if r is not None and r in seen:
            return f"the row of rollout {r} appears twice (lines {seen[r] + 2} and {i + 2}): a duplicated row"
        if r is not None:
            seen[r] = i
    want = [_rollout(r, header) for r in kept]
    have = [_rollout(r, header) for r in disk]
    missing = [r for r in want if r is not None and r not in seen]
    if missing:
        return (
            f"the rows of rollouts {_ranges(missing)} are missing ({len(missing)} of the {len(kept)} rows the "
            "checkpoint records)"
        )
    for row, good in zip(disk, kept, strict=False):
        if row != good:
            cols = [header[j] for j in range(min(len(row), len(good), len(header))) if row[j] != good[j]]
            return (
                f"the row of rollout {_rollout(good, header)} differs from the checkpoint's copy (column "
                f"{', '.join(cols) or 'count'})"
            )
    if have[: len(want)] != want:
        return "its rows are out of order"
    return "its text differs from the checkpoint's copy"


def _ranges(numbers: list[int]) -> str:
    """``[6, 7, 8, 10]`` -> ``"6-8, 10"``."""
    parts: list[list[int]] = []
    for n in numbers:
        if parts and n == parts[-1][-1] + 1:
            parts[-1].append(n)
        else:
            parts.append([n])
    return ", ".join(f"{p[0]}-{p[-1]}" if len(p) > 1 else str(p[0]) for p in parts)


def _numbering_problem(numbers: list[int]) -> str | None:
    """What is wrong with rollout numbers that should run on by one (None: nothing)."""
    seen: set[int] = set()
    for i, n in enumerate(numbers):
        if n in seen:
            return f"the row of rollout {n} appears twice: a duplicated row"
        seen.add(n)
        if i and n != numbers[i - 1] + 1:
            return (
                f"the rows of rollouts {_ranges(list(range(numbers[i - 1] + 1, n)))} are missing"
                if n > numbers[i - 1]
                else "its rows are out of order"
            )
    return None


def check_log(
    path: Path, record: dict[str, Any] | None, rollout: int, checkpoint: Path, same_dir: bool = True
) -> tuple[list[str], list[list[str]]] | None:
    """(header, rows) that ``path`` keeps when a run resumes from a checkpoint at ``rollout`` (None: no log yet);
    LogDamaged if it does not match.

    The file must begin with exactly the rows the checkpoint records. After
    them may come rows of later rollouts (a run killed between logging a row
    and its next checkpoint): those up to ``rollout`` are kept (a ``best.pt``
    is saved just before its rollout's row), the rest dropped. Anything else
    (rows missing, duplicated or changed, the file deleted or garbled) is damage.

    Args:
        path: the run's ``progress.csv``.
        record: the checkpoint's ``log`` section (:meth:`RunLog.record`); None for a checkpoint without one, whose
            log is only checked for rollouts numbered on by one, each once.
        rollout: the checkpoint's rollout counter.
        checkpoint: the checkpoint file (the message names it).
        same_dir: ``path`` is the checkpoint's own log (a log missing elsewhere is a new one).
    """
    recorded = (record or {}).get("rows", 0)
    ways = (
        "restore the file, or resume with --repair-log to set it aside and rewrite the log from the checkpoint's copy"
    )
    if not path.exists():
        if same_dir and recorded:
            raise LogDamaged(f"{path} is missing: {checkpoint} records {recorded} rows of it (deleted?); {ways}")
        return None
    data = path.read_bytes()
    if record is None:  # no copy to compare with
        if not data:
            return None
        header, *rows = parse_text(decode(data, path), path)
        keep = [r for r in rows if (n := _rollout(r, header)) is not None and n <= rollout]
        problem = _numbering_problem([_rollout(r, header) for r in keep])
        if problem:
            raise LogDamaged(f"{path} does not match {checkpoint}: {problem}; restore the file")
        return (header, keep) if keep else None
    text = record["text"]
    if hashlib.sha256(text.encode()).hexdigest() != record["sha256"]:
        raise LogDamaged(f"{checkpoint}'s copy of its log fails its SHA-256 check: the checkpoint is damaged")
    good = text.encode()
    kept = parse_text(text, checkpoint) if text else []
    if not data.startswith(good):
        disk_text = decode(data, path)
        disk_text = disk_text[: disk_text.rfind("\n") + 1]  # a row cut short (a truncated file) is read as missing
        disk = parse_text(disk_text, path) if disk_text else []
        if not disk:
            what = "it is empty"
        elif kept and disk[0] != kept[0]:
            what = "its header differs from the run's columns"
        else:
            what = _diagnose(disk[1:], kept[1:], kept[0] if kept else disk[0])
        raise LogDamaged(f"{path} does not match {checkpoint}: {what}; {ways} of its {recorded} rows")
    rest = decode(data[len(good) :], path)
    rest = rest[: rest.rfind("\n") + 1]  # a row cut short by a kill is dropped
    later = parse_text(rest, path) if rest else []
    if not kept:  # the checkpoint came before the first row: the file's header must be the run's
        if not later:
            return None
        kept, later = later[:1], later[1:]
    header, rows = kept[0], kept[1:]
    expect = (_rollout(rows[-1], header) or 0) + 1 if rows else 1
    for i, row in enumerate(later):
        n = _rollout(row, header)
        if len(row) != len(header) or n != expect + i:
            shown = f"rollout {n}" if n is not None else repr(",".join(row)[:40])
            raise LogDamaged(
                f"{path} does not match {checkpoint}: row {len(rows) + i + 1}, after the {recorded} rows "
                f"the checkpoint records, is {shown}, not rollout {expect + i}; {ways}"
            )
        if n <= rollout:
            rows.append(row)
    return header, rows


def resume_log(
    path: Path, record: dict[str, Any] | None, rollout: int, checkpoint: Path, same_dir: bool, repair: bool
) -> tuple[tuple[list[str], list[list[str]]] | None, Path | None]:
    """The log a run resumes with: :func:`check_log`'s (header, rows), or with ``repair`` a damaged log rewritten
    (:func:`repair_log`).

    Args:
        path, record, rollout, checkpoint, same_dir: as :func:`check_log`.
        repair: keep a damaged log aside and rewrite it from the checkpoint's copy, instead of raising
            :class:`LogDamaged`.

    Returns:
        ((header, rows) or None, where a damaged log was kept aside or None).
    """
    try:
        return check_log(path, record, rollout, checkpoint, same_dir), None
    except LogDamaged:
        if not repair:
            raise
        return repair_log(path, record, checkpoint)


def aside_name(path: Path) -> Path:
    """Where :func:`repair_log` keeps a damaged ``path``: ``progress.csv.damaged`` (``.damaged-2``, ... if taken)."""
    candidate, k = path.with_name(path.name + ".damaged"), 1
    while candidate.exists():
        k += 1
        candidate = path.with_name(f"{path.name}.damaged-{k}")
    return candidate


def repair_log(
    path: Path, record: dict[str, Any] | None, checkpoint: Path
) -> tuple[tuple[list[str], list[list[str]]] | None, Path | None]:
    """Keep a damaged log aside (:func:`aside_name`) and rewrite ``path`` from the checkpoint's copy; ((header, rows) or
    None, where the old file went).

    Raises:
        LogDamaged: the checkpoint holds no copy of the log to rewrite it from.
    """
    if record is None:
        raise LogDamaged(
            f"--repair-log: {checkpoint} holds no copy of its log to rewrite {path} from; restore the file "
            "from a backup"
        )
    aside = None
    if path.exists():
        aside = aside_name(path)
        os.replace(path, aside)
    text = record["text"]
    if text:
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:
            with open(tmp, "w", newline="") as f:
                f.write(text)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
    rows = parse_text(text, checkpoint) if text else []
    return ((rows[0], rows[1:]) if rows else None), aside


__all__ = [
    "LOG_NAME",
    "LogDamaged",
    "RunLog",
    "aside_name",
    "check_log",
    "decode",
    "format_row",
    "parse_text",
    "read_log",
    "repair_log",
]
