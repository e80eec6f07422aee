"""Checks of notebooks 04 (ablations) and 05 (algorithms): reading w_to from a run's log, the median over seeds."""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable

import numpy as np

from gddpg.course import ExerciseWrong
from gddpg.course import solutions as ref
from gddpg.course.checks.compare import _call, _diagnose, _done


def synthetic_log(seed: int = 0) -> list[dict]:
    """A progress.csv-like log of a guided run: supervisor phases interleaved with actor rollouts."""
    rng = np.random.default_rng(seed)
    rows, n = [], 0
    for epoch in range(4):
        for phase in ["trajopt0", "trajopt1", "final"] + ["ddpg"] * int(rng.integers(2, 6)):
            rows.append({"rollout": n, "epoch": epoch, "phase": phase})
            n += 1
    return rows


def check_w_to_from_log(
    fn: Callable,
    rows: list[dict] | None = None,
    c: float | None = None,
    logged: list[float] | None = None,
    seed: int = 0,
) -> str:
    """``fn(rows, c) -> list``: on a synthetic log (random c), and on ``rows`` with the ``logged`` weights when
    given."""
    rng = np.random.default_rng(seed)
    syn, c_syn = synthetic_log(seed), float(rng.uniform(2, 20))
    got = _call(fn, "w_to_from_log", syn, c_syn)
    actor = [r for r in syn if r["phase"] == "ddpg"]
    n_all = [i for i, r in enumerate(syn) if r["phase"] == "ddpg"]
    _diagnose(
        "w_to_from_log",
        list(map(float, got)) if isinstance(got, (list, tuple, np.ndarray)) else got,
        ref.w_to_from_log(syn, c_syn),
        [
            (
                "it counts the supervisor's rollouts in N_roll: only earlier actor rollouts (phase 'ddpg') advance it",
                [c_syn / (c_syn + i) for i in n_all],
            ),
            (
                "it counts the current rollout in N_roll: the first actor rollout has N_roll = 0 (w_to = 1)",
                [c_syn / (c_syn + k + 1) for k in range(len(actor))],
            ),
            (
                "it returns a weight for every row: one per actor rollout (phase 'ddpg') only",
                [c_syn / (c_syn + i) for i in range(len(syn))],
            ),
        ],
        "differs from c / (c + N_roll), N_roll the actor rollouts before this one",
    )
    extra = ""
    if rows is not None:
        mine = fn(rows, c)
        if logged is not None and not (len(mine) == len(logged) > 0 and np.allclose(mine, logged)):
            raise ExerciseWrong(
                "w_to_from_log: disagrees with the logged w_to column of the run (first values "
                f"{list(np.round(mine[:4], 4))} against {list(np.round(logged[:4], 4))})"
            )
        extra = f", and on the run's {len(mine)} actor rollouts (w_to {mine[0]:.3f} to {mine[-1]:.3g})"
    return _done(f"w_to per actor rollout on a synthetic log (c = {c_syn:.2f}){extra}")


def check_median_over_seeds(fn: Callable, cases: list[tuple[list, list]] | None = None, seed: int = 0) -> str:
    """``fn(values, ran) -> (median, is_lower_bound)`` against :class:`gddpg.experiments.analysis.Spread`, hand-made and
    random cases."""
    from gddpg.experiments.analysis import Spread

    rng = np.random.default_rng(seed)
    fixed = [
        ([100, None, 300], [600] * 3),
        ([None, None, 200], [600] * 3),
        ([100, None], [600] * 2),
        ([100, 200, None, None], [600] * 4),
        ([40, 80, 20, 60], [600] * 4),
        ([None], [8]),
        ([300, 400, None], [600, 600, 200]),
    ]
    rand = []
    for _ in range(30):
        k = int(rng.integers(1, 6))
        ran = [int(x) for x in rng.choice([200, 600], k)]
        values = [None if rng.random() < 0.4 else int(rng.integers(20, r)) for r in ran]
        rand.append((values, ran))
    all_cases = fixed + rand + list(cases or [])

    def spread(values, ran):
        s = Spread(values, [r if v is None else v for v, r in zip(values, ran)])
        return [float(s.median), float(s.median_beyond)]

    got = []
    for values, ran in all_cases:
        out = _call(fn, "median_over_seeds", values, ran)
        got.append(
            [float(out[0]), float(bool(out[1]))]
            if isinstance(out, (tuple, list)) and len(out) == 2
            else [math.nan, math.nan]
        )
    expected = [spread(v, r) for v, r in all_cases]

    def dropped(values, ran):
        kept = [v for v in values if v is not None]
        return [float(statistics.median(kept)) if kept else math.nan, 0.0]

    _diagnose(
        "median_over_seeds",
        got,
        expected,
        [
            (
                "it drops the unreached seeds: count each at the rollouts it ran (its lower bound), never leave it out",
                [dropped(v, r) for v, r in all_cases],
            ),
            (
                "it never reports a lower bound: where the median depends on an unreached seed it is only a lower "
                "bound (compare with the median with those seeds at infinity)",
                [[e[0], 0.0] for e in expected],
            ),
            (
                "it calls every median with an unreached seed a lower bound: it is exact where the median is the same "
                "with those seeds at infinity",
                [[e[0], float(any(v is None for v in vals))] for e, (vals, _) in zip(expected, all_cases)],
            ),
            (
                "it counts unreached seeds at the budget of the others: a run stopped early only bounds its own value, "
                "at the rollouts it ran",
                [spread(v, [max(r)] * len(r)) for v, r in all_cases],
            ),
        ],
        "differs from summarize's Spread (median with unreached seeds at the rollouts they ran, lower bound where it "
        "depends on them)",
        atol=0,
    )
    return _done(
        f"{len(all_cases)} cases agree with Spread, e.g. [300, 400, None] having run [600, 600, 200] -> "
        f"{tuple(fn([300, 400, None], [600, 600, 200]))}"
    )
