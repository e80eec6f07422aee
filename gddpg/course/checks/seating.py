"""Checks of notebook 00 (the assembly env): when the peg counts as seated."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from gddpg.course import ExerciseWrong
from gddpg.course import solutions as ref
from gddpg.course.checks.compare import _call, _done
from gddpg.sim.env import SUCCESS_TOLERANCE


def check_seated(fn: Callable, geometry: Any, traces: list[dict] | tuple = (), n: int = 400, seed: int = 0) -> str:
    """``fn(depth, lateral, geometry) -> bool`` on random points around both thresholds, then on recorded traces."""
    rng = np.random.default_rng(seed)
    D, W = geometry.depth, geometry.hole_half_width
    depth = D - SUCCESS_TOLERANCE + rng.uniform(-1e-3, 1e-3, n)  # straddles the 0.5 mm tolerance
    lateral = rng.uniform(0.0, 3.0 * W, n)  # off-centre and tilted parts: inside and outside the opening
    got = np.array([bool(_call(fn, "seated", d, lat, geometry)) for d, lat in zip(depth, lateral)])
    expected = np.array([ref.seated(d, lat, geometry) for d, lat in zip(depth, lateral)])
    tol = depth >= D - SUCCESS_TOLERANCE
    inside = lateral < W
    mistakes = [
        (
            "it leaves out the lateral test: a brick at full depth but outside the opening "
            "(lateral >= geometry.hole_half_width) is not seated",
            tol,
        ),
        (
            "it leaves out the 0.5 mm tolerance: seated means depth >= geometry.depth - 0.5 mm "
            "(gddpg.sim.env.SUCCESS_TOLERANCE)",
            (depth >= D) & inside,
        ),
        (
            "its tolerance has the wrong sign: seated means depth >= geometry.depth - 0.5 mm, not + 0.5 mm",
            (depth >= D + SUCCESS_TOLERANCE) & inside,
        ),
        (
            "it compares the lateral error with the full width: the limit is the half-width, geometry.hole_half_width",
            tol & (lateral < 2 * W),
        ),
    ]
    if not np.array_equal(got, expected):
        for message, wrong in mistakes:
            if np.array_equal(got, wrong):
                raise ExerciseWrong(f"seated: {message}")
        i = int(np.flatnonzero(got != expected)[0])
        raise ExerciseWrong(
            f"seated: wrong at depth {depth[i] * 1e3:.3f} mm, lateral {lateral[i] * 1e3:.3f} mm (full depth "
            f"{D * 1e3:.1f} mm, half-width {W * 1e3:.2f} mm): expected {bool(expected[i])}"
        )
    for k, trace in enumerate(traces):
        mine = np.array([bool(fn(d, lat, geometry)) for d, lat in zip(trace["depth"], trace["lateral"])])
        if not np.array_equal(mine, np.asarray(trace["success"], bool)):
            t = int(np.flatnonzero(mine != np.asarray(trace["success"], bool))[0])
            raise ExerciseWrong(f"seated: disagrees with the env's info['success'] on trace {k} at step {t}")
    return _done(f"seated() agrees with the env's criterion on {n} random points and {len(traces)} recorded traces")
