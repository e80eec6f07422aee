"""Input validation for every layer: each error names the option, its allowed range or choices, and the value given.

The one module of checks (the env's options, the learners' configs, the
trajectory optimizer's arguments, the commands' counts); a ValueError from
any of them is bad input, which ``gddpg`` prints as one line (exit 2).

Imports of gddpg: none.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

_NUMBERS = (int, float, np.integer, np.floating)
_INTEGERS = (int, np.integer)


def _show(x: float) -> str:
    return "inf" if x == math.inf else str(x) if isinstance(x, _INTEGERS) else f"{x:g}"


def check_number(
    name: str,
    value: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    integer: bool = False,
    lo_open: bool = False,
    unit: str = "",
) -> Any:
    """``value`` (a float, or an int if ``integer``) if it is a finite number in [lo, hi] ((lo, hi] if ``lo_open``),
    else ValueError.

    Args:
        name: the option, as the message names it.
        value: what was given (a bool is not a number here).
        lo, hi: the allowed range.
        integer: only integers are allowed.
        lo_open: ``lo`` itself is not allowed.
        unit: appended to the range in the message (e.g. ``" m"``).
    """
    ok = isinstance(value, _INTEGERS if integer else _NUMBERS) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (lo < value if lo_open else lo <= value) and value <= hi
    if not ok:
        raise ValueError(
            f"{name} must be {'an integer' if integer else 'a number'} in "
            f"{'(' if lo_open else '['}{_show(lo)}, {_show(hi)}]{unit}; got {value!r}"
        )
    return int(value) if integer else float(value)


def check_positive(name: str, value: Any, lo: float = 0.0, hi: float = math.inf, inclusive_lo: bool = False) -> float:
    """``value`` as a float in (lo, hi] (or [lo, hi] with ``inclusive_lo``): :func:`check_number` with an open lower
    bound by default."""
    return check_number(name, value, lo, hi, lo_open=not inclusive_lo)


def check_int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """``value`` as an int in [lo, hi] (no upper bound when ``hi`` is None)."""
    return check_number(name, value, lo, math.inf if hi is None else hi, integer=True)


def check_count(name: str, value: Any) -> int:
    """``value`` if it is an integer >= 1 (a number of episodes, rollouts, ...), else ValueError naming ``name``."""
    if not isinstance(value, _INTEGERS) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1; got {value!r}")
    return int(value)


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices``, else ValueError listing them."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")
    return value


def check_fractions(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` (one number or one per dimension) broadcast to ``shape`` as float64, if every entry lies in (0, 1];
    else ValueError naming ``name``."""
    b = np.array(np.broadcast_to(np.asarray(value, dtype=np.float64), shape))  # a writable copy, not a broadcast view
    if not np.all((b > 0) & (b <= 1)):
        raise ValueError(f"{name} must lie in (0, 1] in every dimension; got {b.tolist()}")
    return b


def check_array(name: str, value: Any, ndim: int, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """``value`` as a finite float64 array of ``ndim`` dimensions (``None`` in ``shape`` matches any size)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-d array; got shape {arr.shape}")
    if shape is not None:
        for axis, (got, want) in enumerate(zip(arr.shape, shape, strict=True)):
            if want is not None and got != want:
                raise ValueError(
                    f"{name} must have shape {tuple('*' if s is None else s for s in shape)}; got "
                    f"{arr.shape} (axis {axis})"
                )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


__all__ = [
    "check_array",
    "check_choice",
    "check_count",
    "check_fractions",
    "check_int",
    "check_number",
    "check_positive",
]
