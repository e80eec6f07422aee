"""The shared comparison of every check: call the learner's function, compare with the reference, name the
mistake or show got against expected, print the one-line success."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from gddpg.course import ExerciseWrong, unfinished


def _call(fn: Callable, name: str, *args: Any) -> Any:
    try:
        return fn(*args)
    except NotImplementedError as e:
        raise unfinished(name, str(e)) from None


def _as_np(x: Any) -> Any:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    if isinstance(x, (tuple, list)):
        return [_as_np(v) for v in x]
    return x


def _close(a: Any, b: Any, rtol: float = 1e-6, atol: float = 1e-9) -> bool:
    a, b = _as_np(a), _as_np(b)
    if isinstance(a, list) or isinstance(b, list):
        return (
            isinstance(a, list)
            and isinstance(b, list)
            and len(a) == len(b)
            and all(_close(x, y, rtol, atol) for x, y in zip(a, b))
        )
    try:
        a, b = np.asarray(a, float), np.asarray(b, float)
    except (TypeError, ValueError):
        return False
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=rtol, atol=atol, equal_nan=True))


def _flat(x: Any) -> np.ndarray | None:
    x = _as_np(x)
    try:
        if isinstance(x, list):
            return np.concatenate([np.ravel(np.asarray(_as_np(v), float)) for v in x]) if x else np.zeros(0)
        return np.ravel(np.asarray(x, float))
    except (TypeError, ValueError):
        return None


def got_vs_expected(got: Any, expected: Any, where: Callable[[int], str] | None = None) -> str:
    """Where ``got`` and ``expected`` differ most, in numbers: "got 0.412 against expected 0.824 at element 3 of 5
    (inputs)".

    Args:
        got: the learner's result (tensor, array, number, or a list/tuple of those).
        expected: the reference result, the same structure.
        where: element index -> a description of the check's input there (optional).
    """
    g, e = _flat(got), _flat(expected)
    if g is None:
        return f"got {type(_as_np(got)).__name__} {str(got)[:60]!r}, expected numbers"
    if g.shape != e.shape:
        shape = getattr(_as_np(got), "shape", None)
        got_shape = f" (shape {tuple(shape)})" if shape is not None else ""
        expected_shape = (
            f" (shape {tuple(np.shape(_as_np(expected)))})" if not isinstance(_as_np(expected), list) else ""
        )
        return f"got {g.size} numbers{got_shape}, expected {e.size}{expected_shape}"
    bad = np.abs(np.nan_to_num(g - e, nan=np.inf))
    i = int(np.argmax(bad))
    at = f" at element {i} of {e.size}" if e.size > 1 else ""
    inputs = f" (input: {where(i)})" if where is not None else ""
    return f"got {g[i]:.6g} against expected {e[i]:.6g}{at}{inputs}"


def _diagnose(
    name: str,
    got: Any,
    expected: Any,
    mistakes: list[tuple[str, Any]],
    otherwise: str,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    where: Callable[[int], str] | None = None,
) -> None:
    if _close(got, expected, rtol, atol):
        return
    for message, wrong in mistakes:
        if _close(got, wrong, rtol, atol):
            raise ExerciseWrong(f"{name}: {message}")
    raise ExerciseWrong(f"{name}: {otherwise}: {got_vs_expected(got, expected, where)}")


def _done(msg: str) -> str:
    print("correct:", msg)
    return msg
