"""The text grammar of option values: config fields (``gddpg train`` flags, ``gddpg sweep`` overrides) and env options (``--env KEY=VALUE``).

One grammar for both commands: a tuple of integers is ``400x300`` (or
``400,300`` where a comma is free), numbers as Python writes them (an
integer also as ``1e6``), ``true``/``false``, ``none``.
"""

from __future__ import annotations

import types
import typing
from typing import Any


def parse_value(text: str) -> Any:
    """``"3"`` → 3, ``"0.5"`` → 0.5, ``"true"``/``"false"`` → bool, ``"none"`` → None, else the string (a value of unknown type, e.g. an env option)."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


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
        return tuple(int(x) for x in text.replace(" ", "").replace("x", ",").split(",") if x)
    if tp is bool:
        low = text.strip().lower()
        if low not in ("true", "false", "1", "0"):
            raise ValueError(f"not a bool: {text!r}")
        return low in ("true", "1")
    if tp is int:
        return int(float(text)) if "e" in text.lower() else int(text)
    if tp is float:
        return float(text)
    return text


def _bool_env_options() -> set[str]:
    """The assembly env's True/False options (their ``--env`` value may also be written 1 or 0)."""
    import inspect

    from gddpg.sim.env import AssemblyEnv

    return {p.name for p in inspect.signature(AssemblyEnv.__init__).parameters.values() if isinstance(p.default, bool)}


def parse_options(items: list[str] | None, flag: str) -> dict[str, Any]:
    """``["a=1", "b=x"]`` → ``{"a": 1, "b": "x"}`` (values by :func:`parse_value`); ``flag`` names the option in the error."""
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
    flags = _bool_env_options() if out else set()
    for key in flags & set(out):
        if type(out[key]) is int and out[key] in (0, 1):
            out[key] = bool(out[key])
    return out


__all__ = ["parse_env_options", "parse_field", "parse_options", "parse_value"]
