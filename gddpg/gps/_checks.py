"""Input validation shared by the :mod:`gddpg.gps` modules (errors name the option and its allowed range)."""

from __future__ import annotations

from typing import Any

import numpy as np


def check_array(name: str, value: Any, ndim: int, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """``value`` as a finite float64 array of ``ndim`` dimensions (``None`` in ``shape`` matches any size)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-d array; got shape {arr.shape}")
    if shape is not None:
        for axis, (got, want) in enumerate(zip(arr.shape, shape, strict=True)):
            if want is not None and got != want:
                raise ValueError(f"{name} must have shape {tuple('*' if s is None else s for s in shape)}; got {arr.shape} (axis {axis})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def check_positive(name: str, value: Any, lo: float = 0.0, hi: float = np.inf, inclusive_lo: bool = False) -> float:
    """``value`` as a float in (lo, hi] (or [lo, hi] with ``inclusive_lo``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number in {'[' if inclusive_lo else '('}{lo:g}, {hi:g}]; got {value!r}")
    v = float(value)
    if not (v >= lo if inclusive_lo else v > lo) or not v <= hi or not np.isfinite(v):
        raise ValueError(f"{name} must be a number in {'[' if inclusive_lo else '('}{lo:g}, {hi:g}]; got {value!r}")
    return v


def check_int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """``value`` as an int in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo or (hi is not None and value > hi):
        raise ValueError(f"{name} must be an integer in [{lo}, {'inf' if hi is None else hi}]; got {value!r}")
    return int(value)


def symmetrize(a: np.ndarray) -> np.ndarray:
    """0.5 (A + A^T) over the last two axes."""
    return 0.5 * (a + np.swapaxes(a, -1, -2))
