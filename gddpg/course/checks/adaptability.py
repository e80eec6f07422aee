"""Checks of notebook 06 (adaptability): the zero-offset row of the adaptability table."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gddpg.course import ExerciseWrong, unfinished
from gddpg.course import solutions as ref
from gddpg.course.checks.compare import _done


def check_offset_zero_row(
    fn: Callable, agent: Any, scaling: Any, info: dict, episodes: int, table_row: Any = None
) -> str:
    """``fn(agent, scaling, info, episodes) -> (success_rate, mean_depth_mm)``: the adaptability table's offset-0 row,
    exactly."""
    try:
        got = fn(agent, scaling, info, episodes)
    except NotImplementedError as e:
        raise unfinished("offset_zero_row", str(e)) from None
    except ValueError as e:
        if "action" in str(e) and "shape" in str(e):
            raise ExerciseWrong(
                f"offset_zero_row: the env rejected the policy's action ({e}): build it with the checkpoint's options, "
                f"gddpg.make_env(info['task'], **{{**info['env_options'], 'hole_offset': 0.0}}) (it was trained with "
                f"{info['env_options']})"
            ) from None
        raise
    expected = ref.offset_zero_row(agent, scaling, info, episodes)
    if not (isinstance(got, (tuple, list)) and len(got) == 2):
        raise ExerciseWrong("offset_zero_row: return (success_rate, mean_depth_mm)")
    success, depth = float(got[0]), float(got[1])
    if success == expected[0] and abs(depth - expected[1]) <= 1e-9 * max(1.0, abs(expected[1])):
        if table_row is not None and not (
            table_row.success_rate == expected[0] and abs(table_row.mean_depth_mm - expected[1]) <= 1e-6
        ):
            raise ExerciseWrong(
                f"offset_zero_row: right, but the table row differs ({table_row.success_rate}, "
                f"{table_row.mean_depth_mm}): was it computed with seed 0?"
            )
        return _done(f"success rate {success:.3f}, mean depth {depth:.6f} mm, as the table's offset-0 row")
    if abs(depth - 1e3 * expected[1]) < 1e-6 or abs(depth - 1e-3 * expected[1]) < 1e-9:
        raise ExerciseWrong(
            "offset_zero_row: the depth is in the wrong unit: info['insertion_depth'] is in metres, the row is in mm"
        )
    raise ExerciseWrong(
        f"offset_zero_row: ({success:.3f}, {depth:.6f} mm) differs from the table's ({expected[0]:.3f}, "
        f"{expected[1]:.6f} mm): "
        "the episodes must be evaluate_policy's with seed 0 (the table's), on the checkpoint's env options with "
        "hole_offset 0"
    )
