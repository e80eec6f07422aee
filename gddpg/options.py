"""The text grammar of option values: config fields (``gddpg train`` flags, ``gddpg sweep`` overrides) and env options
(``--env KEY=VALUE``).

One grammar for every command's flags and options: a tuple of integers is
``400x300`` (or ``400,300`` where a comma is free), numbers as Python writes
them, an integer also as ``1e6`` or ``1_000`` (but not ``1.5``: an integer is
integral), ``true``/``false``, ``none``. :func:`int_arg` is the argparse type
of every integer flag (``--rollouts 1e6``), :func:`parse_field` the reader of
config fields, :func:`parse_value` of untyped options (``--env KEY=VALUE``).

Imports of gddpg: sim.
"""

from __future__ import annotations

import argparse
import decimal
import types
import typing
from typing import Any

MAX_INT_DIGITS = 18  # an integer written 1e999999999 is refused, not expanded


def parse_int(text: str) -> int:
    """An integer from ``"1000"``, ``"1_000"``, ``"1e6"`` or ``"2.0"``; ValueError for ``"1.5"``, ``"1e-3"``, ``"abc"``
    or more than 18 digits.

    Args:
        text: what was written.
    """
    t = text.strip()
    try:
        return int(t)
    except ValueError:
        pass
    try:
        d = decimal.Decimal(t)
    except decimal.InvalidOperation:
        raise ValueError(f"not an integer: {text!r}") from None
    if not d.is_finite() or d != d.to_integral_value():
        raise ValueError(f"not an integer: {text!r}")
    if d and d.adjusted() >= MAX_INT_DIGITS:
        raise ValueError(f"integer too large: {text!r} (at most {MAX_INT_DIGITS} digits)")
    return int(d)


def int_arg(text: str) -> int:
    """The argparse ``type`` of an integer flag: :func:`parse_int` (``--rollouts 1e6``; argparse names the flag in the
    error)."""
    return parse_int(text)


int_arg.__name__ = "int"  # argparse's message: "argument --rollouts: invalid int value: '1.5'"


def parse_sizes(text: str) -> tuple[int, ...]:
    """``"400x300"`` or ``"400,300"`` -> ``(400, 300)``; ValueError for anything else (the config checks the sizes'
    range)."""
    parts = text.replace(" ", "").replace("x", ",").split(",")
    try:
        return tuple(parse_int(x) for x in parts if x)
    except ValueError:
        raise ValueError(f"not integers written like 400x300: {text!r}") from None


def parse_value(text: str) -> Any:
    """``"3"`` → 3, ``"1e3"`` → 1000, ``"0.5"`` → 0.5, ``"true"``/``"false"`` → bool, ``"none"`` → None, else the string
    (a value of unknown type, e.g. an env option).

    An integer written with an exponent and no point (``1e3``) is an int, as
    :func:`parse_int` reads it; ``1e-4`` and ``2.5`` are floats.
    """
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    if "e" in low and "." not in low and "-" not in low.partition("e")[2]:
        try:
            return parse_int(text)
        except ValueError:
            pass
    return value


def parse_field(tp: Any, text: str) -> Any:
    """A config field's value from its text, one grammar for ``gddpg train``'s flags and ``gddpg sweep``'s overrides.

    A tuple of integers is written ``400x300`` (``400,300`` is read too,
    where a comma is free to use: the train flags); an integer ``1000`` or
    ``1e6``; a bool ``true``/``false`` (or ``1``/``0``); an optional field
    takes ``none``; a string is kept as written.

    Args:
        tp: the field's type (:func:`field_types`).
        text: what was written.

    Raises ValueError when ``text`` is not a value of ``tp``.
    """
    args = typing.get_args(tp)
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        if type(None) in args and text.strip().lower() in ("none", "null"):
            return None
        kinds = [a for a in args if a is not type(None)]
        for kind in kinds[:-1]:  # the first kind the text is a value of (float | str: a number, else the word)
            try:
                return parse_field(kind, text)
            except ValueError:
                pass
        return parse_field(kinds[-1], text)
    if typing.get_origin(tp) is tuple:
        return parse_sizes(text)
    if tp is bool:
        low = text.strip().lower()
        if low not in ("true", "false", "1", "0"):
            raise ValueError(f"not a bool: {text!r}")
        return low in ("true", "1")
    if tp is int:
        return parse_int(text)
    if tp is float:
        return float(text)
    return text


def parse_options(items: list[str] | None, flag: str) -> dict[str, Any]:
    """``["a=1", "b=x"]`` → ``{"a": 1, "b": "x"}`` (values by :func:`parse_value`); ``flag`` names the option in the
    error."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"{flag} must be KEY=VALUE; got {item!r}")
        out[key.strip()] = parse_value(value)
    return out


def parse_env_options(items: list[str] | None) -> dict[str, Any]:
    """``["action_mode=cartesian", "horizon=100"]`` → ``{"action_mode": "cartesian", "horizon": 100}``.

    A True/False option of the assembly env takes ``true``/``false``/``1``/``0``;
    a range is numbers separated by commas (``clearance_range=0,1e-4`` → ``(0.0, 1e-4)``;
    ``--env`` repeats, so a comma is free here); any other value is left for
    the env to reject (a ValueError naming the option).
    """
    out = parse_options(items, "--env")
    for key, value in out.items():
        if isinstance(value, str) and "," in value:
            parts = [parse_value(p) for p in value.split(",")]
            if all(isinstance(p, (int, float)) and not isinstance(p, bool) for p in parts):
                out[key] = tuple(float(p) for p in parts)
    from gddpg.sim.options import flag_options

    flags = flag_options() if out else set()
    for key in flags & set(out):
        if type(out[key]) is int and out[key] in (0, 1):
            out[key] = bool(out[key])
    return out


def out_arg(text: str) -> str:
    """The argparse ``type`` of an output directory or file flag: not empty (an unset shell variable would write into
    the current directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "must name a directory or file; got an empty string (an unset shell variable?)"
        )
    return text


def out_path(text: str):
    """:func:`out_arg` as a :class:`pathlib.Path`."""
    from pathlib import Path

    return Path(out_arg(text))


out_path.__name__ = "path"


def attach_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``--flag -5x3`` -> ``--flag=-5x3`` for each flag of ``parser`` that takes a value, so a value that starts with
    ``-`` reaches the flag's own check.

    (argparse reads ``-5x3``, unlike ``-5``, as an option, and would answer "expected one argument".)

    Args:
        parser: the command's parser.
        argv: its arguments.
    """
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        action = parser._option_string_actions.get(prev) if prev.startswith("--") else None  # noqa: SLF001 (argparse has no public lookup)
        if (
            action is not None
            and action.nargs is None
            and len(tok) > 1
            and tok[0] == "-"
            and (tok[1].isdigit() or tok[1] == ".")
        ):
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out


__all__ = [
    "attach_values",
    "int_arg",
    "out_arg",
    "out_path",
    "parse_env_options",
    "parse_field",
    "parse_int",
    "parse_options",
    "parse_sizes",
    "parse_value",
]
