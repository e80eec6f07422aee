"""Checks of notebook 07 (the sandbox): the success rate under a force limit."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gddpg.course import solutions as ref
from gddpg.course.checks.compare import _call, _diagnose, _done


def check_safe_success(fn: Callable, seed: int = 0) -> str:
    """``fn(finals, limit) -> float`` on random episode endings (seated or not, peak forces around the limit)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(20):
        n = int(rng.integers(1, 12))
        limit = float(rng.choice([150.0, 80.0]))
        finals = [
            {"success": bool(rng.random() < 0.6), "peak_force": float(limit * rng.uniform(0.2, 3.0))} for _ in range(n)
        ]
        finals[0]["peak_force"] = limit  # exactly at the limit: a stop at 150 N means 150 N is already too much
        cases.append((finals, limit))
    got = [float(_call(fn, "safe_success", f, lim)) for f, lim in cases]

    def each(
        score: Callable[[dict, float], bool], over: Callable[[list[dict]], list[dict]] = lambda f: f
    ) -> list[float]:
        return [sum(score(x, lim) for x in over(f)) / max(1, len(over(f))) for f, lim in cases]

    _diagnose(
        "safe_success",
        got,
        [ref.safe_success(f, lim) for f, lim in cases],
        [
            (
                "it counts every seated episode: the project asks for seated *and* a peak force under the limit",
                each(lambda x, lim: x["success"]),
            ),
            (
                "it counts every gentle episode: an episode under the force limit that did not seat is no success",
                each(lambda x, lim: x["peak_force"] < lim),
            ),
            (
                "it lets an episode at exactly the limit pass: the force must stay below it",
                each(lambda x, lim: x["success"] and x["peak_force"] <= lim),
            ),
            (
                "it divides by the seated episodes only: the score is a fraction of all the episodes",
                each(lambda x, lim: x["peak_force"] < lim, lambda f: [x for x in f if x["success"]]),
            ),
            (
                "it returns a count: return the fraction of the episodes",
                [sum(bool(x["success"]) and x["peak_force"] < lim for x in f) for f, lim in cases],
            ),
        ],
        "differs from the fraction of episodes seated under the limit",
        where=lambda i: f"{len(cases[i][0])} episodes, limit {cases[i][1]:g} N",
    )
    return _done(f"the fraction seated under the force limit on {len(cases)} random sets of episodes")
