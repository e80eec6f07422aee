"""Analysis of sweep runs: rollouts and wall time to a success threshold, and the paper's Table I.

Pure functions over ``progress.csv`` rows (``list[dict[str, str]]``, as :mod:`gddpg.experiments.runs` reads a sweep's
runs). A run that never reaches the threshold within the budget counts as beyond the budget: medians and ranges over
seeds that fall on such a run are lower bounds and are shown as ``> value``.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from pathlib import Path

from gddpg.experiments.runs import read_rows
from gddpg.sim.options import FORCE_LIMIT, HONEST_IMPACT_SPEED

# Paper, Table I (Fan, Luo, Tomizuka, ICRA 2019): rollouts and minutes until 90 % success on Lego 2x2, GTX 1070 desktop
PAPER_TABLE1: dict[str, tuple[int, float]] = {"guided-DDPG": (1500, 37.3), "DDPG": (7000, 83.0)}


def _evaluations(rows: list[dict[str, str]], metric: str) -> list[tuple[int, float, float]]:
    """(rollout, wall time s, value) of every row where ``metric`` is filled in."""
    return [
        (int(r["rollout"]), float(r["wall_time"]), float(r[metric])) for r in rows if r.get(metric) not in (None, "")
    ]


def first_reaching(
    rows: list[dict[str, str]], threshold: float, metric: str = "eval_success"
) -> tuple[int | None, float | None]:
    """(rollout, wall time in s) of the first evaluation with ``metric`` >= threshold, or (None, None).

    Args:
        rows: a run's ``progress.csv`` rows.
        threshold: the value to reach (e.g. 0.9 evaluation success).
        metric: the column compared; rows where it is blank are not evaluations.
    """
    for rollout, wall, value in _evaluations(rows, metric):
        if value >= threshold:
            return rollout, wall
    return None, None


def consistent_reaching(
    rows: list[dict[str, str]], threshold: float, metric: str = "eval_success"
) -> tuple[int | None, float | None]:
    """(rollout, wall time in s) of the first evaluation from which every later one of the run stays >= threshold.

    (None, None) when the run's last evaluation is below the threshold (or it has none):
    a run that reached the threshold and then collapsed has not succeeded consistently.

    Args:
        rows: a run's ``progress.csv`` rows.
        threshold: the value every evaluation from then on must reach.
        metric: the column compared; rows where it is blank are not evaluations.
    """
    hit: tuple[int | None, float | None] = (None, None)
    # walk back from the last evaluation while it stays above the threshold
    for rollout, wall, value in reversed(_evaluations(rows, metric)):
        if value < threshold:
            break
        hit = (rollout, wall)
    return hit


@dataclass
class Safety:
    """A run's safety up to a rollout (:func:`safety_counts`).

    Args:
        counted: rollouts counted.
        over_force: rollouts whose peak wrist force passed :data:`~gddpg.sim.options.FORCE_LIMIT` (150 N).
        hard_impacts: rollouts that arrived at the fixture or table faster than
            :data:`~gddpg.sim.options.HONEST_IMPACT_SPEED`, where the contact model's penetration passes 25 um
            (None: a log without the ``impact_speed`` column).
        median_peak_force: median peak wrist force per rollout, N (None: no force logged).
    """

    counted: int
    over_force: int
    hard_impacts: int | None
    median_peak_force: float | None


def safety_counts(rows: list[dict[str, str]], until: int | None = None) -> Safety | None:
    """The safety of a run's rollouts up to rollout ``until`` (all when None): None for a log without ``peak_force``.

    The force count reads each rollout's ``peak_force`` against the 150 N stop whether or not the stop was on (the
    ``protective_stop`` column names only the first limit crossed, and free-space speed passes its 15 mm/s limit in
    every rollout at full torques, hiding the force). Every rollout counts, the supervisor's included.
    """
    if not rows or "peak_force" not in rows[0]:
        return None
    counted = [r for r in rows if until is None or int(r["rollout"]) <= until]
    forces = [float(r["peak_force"]) for r in counted if r.get("peak_force")]
    impacts = None
    if "impact_speed" in rows[0]:
        impacts = sum(float(r["impact_speed"]) > HONEST_IMPACT_SPEED for r in counted if r.get("impact_speed"))
    return Safety(
        len(counted),
        sum(f > FORCE_LIMIT for f in forces),
        impacts,
        statistics.median(forces) if forces else None,
    )


@dataclass
class Spread:
    """Median and min-max over seeds of a quantity some seeds may not have reached.

    Args:
        values: per seed, the value (None: not reached).
        bounds: per seed, the lower bound an unreached seed counts as (its value when reached).
    """

    values: list[float | None]
    bounds: list[float]

    @property
    def median_beyond(self) -> bool:
        """True when the median depends on unreached seeds (then :attr:`median` is only a lower bound)."""
        # unreached seeds at their bounds make the median a lower bound, at +inf an upper one: exact where both agree
        return self.median < self._median_inf()

    def _median_inf(self) -> float:
        return statistics.median([math.inf if v is None else v for v in self.values])

    @property
    def median(self) -> float:
        """The median over seeds, unreached seeds counted at their bounds: exact, or a lower bound
        (:attr:`median_beyond`)."""
        return statistics.median(self.bounds)

    @property
    def low(self) -> tuple[float, bool]:
        """(minimum over seeds, whether it is only a lower bound)."""
        # exact when the smallest bound belongs to a seed that reached (every other seed is at or above its bound)
        i = min(range(len(self.bounds)), key=lambda k: (self.bounds[k], self.values[k] is None))
        return self.bounds[i], self.values[i] is None

    @property
    def high(self) -> tuple[float, bool]:
        """(maximum over seeds, whether it is only a lower bound: some seed did not reach)."""
        return max(self.bounds), any(v is None for v in self.values)

    def __str__(self) -> str:
        """``median [min–max]``, e.g. ``200 [100–> 600]``; ``> x`` where a value is only a lower bound."""
        if not self.values:
            return "n/a"
        fmt = lambda x, beyond: f"> {_num(x)}" if beyond else _num(x)
        return f"{fmt(self.median, self.median_beyond)} [{fmt(*self.low)}–{fmt(*self.high)}]"


def _num(x: float) -> str:
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.1f}"


@dataclass
class SeedStats:
    """One run's measurements.

    Args:
        run: its directory.
        rollouts_run: the last rollout logged.
        minutes_run: its wall time in minutes.
        best: its best evaluation (NaN if none).
        rollouts_to_threshold / minutes_to_threshold: first evaluation >= threshold (None: never).
        rollouts_to_consistent / minutes_to_consistent: first evaluation from which all stay >= threshold (None: never).
        over_force_to_threshold: rollouts over the 150 N force limit up to the first evaluation >= threshold, or up
            to the end of the run when never reached (then a lower bound); None when the log has no safety columns.
        hard_impacts_to_threshold: rollouts that arrived at the fixture or table faster than the contact model's
            honest speed (:func:`safety_counts`) over the same rollouts; None when the log has no ``impact_speed``.
        median_peak_force: median peak wrist force per rollout over the same rollouts, N (None: no safety columns).
    """

    run: Path
    rollouts_run: int
    minutes_run: float
    best: float
    rollouts_to_threshold: int | None
    minutes_to_threshold: float | None
    rollouts_to_consistent: int | None
    minutes_to_consistent: float | None
    over_force_to_threshold: int | None = None
    hard_impacts_to_threshold: int | None = None
    median_peak_force: float | None = None


@dataclass
class LabelSummary:
    """Per-label statistics over seeds (see :func:`summarize`).

    Args:
        label: the sweep label (an algorithm or guided variant, with overrides).
        seeds: per-seed measurements.
        threshold / budget / metric: what was measured against.
        rollouts_to_threshold / minutes_to_threshold / rollouts_to_consistent / minutes_to_consistent:
            spreads over seeds.
        over_force_to_threshold: spread over seeds of the rollouts over the 150 N force limit before the
            threshold (an unreached seed counts at its crossings so far, a lower bound); None without safety columns.
        hard_impacts_to_threshold: the same for arrivals faster than the honest impact speed; None where a seed's log
            has no ``impact_speed``.
    """

    label: str
    seeds: list[SeedStats]
    threshold: float
    budget: int
    metric: str
    rollouts_to_threshold: Spread
    minutes_to_threshold: Spread
    rollouts_to_consistent: Spread
    minutes_to_consistent: Spread
    over_force_to_threshold: Spread | None = None
    hard_impacts_to_threshold: Spread | None = None

    @property
    def median_peak_force(self) -> float | None:
        """Median over seeds of each seed's median peak wrist force per rollout before the threshold, N (None: no safety
        columns)."""
        forces = [s.median_peak_force for s in self.seeds if s.median_peak_force is not None]
        return statistics.median(forces) if forces else None

    @property
    def reached(self) -> int:
        """How many seeds reached the threshold at least once."""
        return sum(s.rollouts_to_threshold is not None for s in self.seeds)

    @property
    def incomplete(self) -> int:
        """How many seeds logged fewer rollouts than the budget (still running or stopped early)."""
        return sum(s.rollouts_run < self.budget for s in self.seeds)


def _spread(seeds: list[SeedStats], attr: str, ran: str) -> Spread:
    """``attr`` over seeds; an unreached seed is bounded by what it ran, its ``ran`` (``rollouts_run`` or
    ``minutes_run``).

    Each bound is at most the seed's true value, and median, min and max are
    monotone in every argument, so the spread's statistics of the bounds are
    lower bounds of the true ones, also for a run cut off before the budget.
    """
    values = [getattr(s, attr) for s in seeds]
    return Spread(values, [v if v is not None else getattr(s, ran) for v, s in zip(values, seeds)])


def summarize(
    runs: dict[str, list[Path]], threshold: float, budget: int, metric: str = "eval_success"
) -> dict[str, LabelSummary]:
    """Per label: each seed's rollouts and minutes to the threshold and to consistent success, with median and range
    over seeds.

    An unreached seed counts as beyond the rollouts it ran (the budget, or
    fewer for a run cut off early) and beyond its own wall time in minutes, so
    a median or maximum that falls on it is a lower bound. A run that went on
    past the budget (one extended later) is measured on its first ``budget``
    rollouts only, so every label is compared within the same budget.

    Args:
        runs: label -> run directories, as :func:`gddpg.experiments.runs.find_runs` gives them.
        threshold: the evaluation value to reach (0.9: the paper's 90 % success).
        budget: the rollout budget per run (the sweep's ``--rollouts``); rows past it are not read.
        metric: the ``progress.csv`` column measured.
    """
    out: dict[str, LabelSummary] = {}
    for label, dirs in runs.items():
        seeds = []
        for d in dirs:
            rows = [r for r in read_rows(d) if int(r["rollout"]) <= budget]
            r1, w1 = first_reaching(rows, threshold, metric)
            r2, w2 = consistent_reaching(rows, threshold, metric)
            evals = [v for _, _, v in _evaluations(rows, metric)]
            last_rollout = int(rows[-1]["rollout"]) if rows else 0
            minutes = float(rows[-1]["wall_time"]) / 60 if rows else 0.0
            safety = safety_counts(rows, r1)
            seeds.append(
                SeedStats(
                    Path(d),
                    last_rollout,
                    minutes,
                    max(evals, default=math.nan),
                    r1,
                    None if w1 is None else w1 / 60,
                    r2,
                    None if w2 is None else w2 / 60,
                    None if safety is None else safety.over_force,
                    None if safety is None else safety.hard_impacts,
                    None if safety is None else safety.median_peak_force,
                )
            )

        out[label] = LabelSummary(
            label,
            seeds,
            threshold,
            budget,
            metric,
            _spread(seeds, "rollouts_to_threshold", "rollouts_run"),
            _spread(seeds, "minutes_to_threshold", "minutes_run"),
            _spread(seeds, "rollouts_to_consistent", "rollouts_run"),
            _spread(seeds, "minutes_to_consistent", "minutes_run"),
            _count_spread(seeds, "over_force_to_threshold"),
            _count_spread(seeds, "hard_impacts_to_threshold"),
        )
    return out


def _count_spread(seeds: list[SeedStats], attr: str) -> Spread | None:
    """A safety count over seeds (an unreached seed's count so far is a lower bound); None unless every seed has it."""
    if not seeds or any(getattr(s, attr) is None for s in seeds):
        return None
    counts = [getattr(s, attr) for s in seeds]
    return Spread([c if s.rollouts_to_threshold is not None else None for c, s in zip(counts, seeds)], counts)


def ratio_line(summary: dict[str, LabelSummary], slow: str = "ddpg", fast: str = "guided-ddpg") -> str | None:
    """``ratio DDPG / guided-DDPG median rollouts to threshold``, a lower bound (``>=``) when ``slow`` did not reach it;
    None unless both are present.

    Args:
        summary: :func:`summarize`'s result.
        slow: the label in the numerator (the paper: DDPG).
        fast: the label in the denominator (the paper: guided-DDPG).
    """
    if slow not in summary or fast not in summary:
        return None
    a, b = summary[slow].rollouts_to_threshold, summary[fast].rollouts_to_threshold
    if b.median_beyond:
        return (
            f"ratio {slow} / {fast} median rollouts to threshold: n/a ({fast} did not reach the threshold in "
            "the median)"
        )
    if a.median_beyond:
        return (
            f"ratio {slow} / {fast} median rollouts to threshold: >= {a.median / b.median:.2f} ({slow} median "
            f"beyond {_num(a.median)}; paper 7000 / 1500 = 4.67)"
        )
    return f"ratio {slow} / {fast} median rollouts to threshold: {a.median / b.median:.2f} (paper 7000 / 1500 = 4.67)"


def safety_ratio_line(summary: dict[str, LabelSummary], unsafe: str = "ddpg", safe: str = "guided-ddpg") -> str | None:
    """``ratio of median rollouts over the 150 N force limit before the threshold``, ``unsafe`` over ``safe`` (the
    paper's safety claim).

    A lower bound (``>=``) when ``unsafe``'s median counts seeds that never
    reached the threshold; n/a when ``safe``'s does (its count would grow) or
    when it is 0. None unless both labels have safety columns.
    """
    if unsafe not in summary or safe not in summary:
        return None
    a, b = summary[unsafe].over_force_to_threshold, summary[safe].over_force_to_threshold
    if a is None or b is None:
        return None
    head = f"ratio {unsafe} / {safe} median rollouts over {FORCE_LIMIT:g} N before the threshold"
    if b.median_beyond or b.median == 0:
        why = f"{safe} did not reach the threshold in the median" if b.median_beyond else f"{safe} crossed none"
        return f"{head}: n/a ({why}; {unsafe} {a}, {safe} {b})"
    return f"{head}: {'>= ' if a.median_beyond else ''}{a.median / b.median:.2f} (target >= 5)"


def table1_markdown(summary: dict[str, LabelSummary], paper: bool = True) -> str:
    """The paper's Table I measured on these runs, as Markdown: one row per label, then the ratio and (optionally) the
    paper's values.

    Args:
        summary: :func:`summarize`'s result.
        paper: append the paper's Table I (guided-DDPG 1500 rollouts, 37.3 min; DDPG 7000, 83 min) for reference.
    """
    if not summary:
        raise ValueError("table1_markdown: no runs to summarize")
    first = next(iter(summary.values()))
    # logs from before the safety columns (peak_force, impact_speed) have none to show
    safety_columns = any(
        s.over_force_to_threshold is not None or s.median_peak_force is not None for s in summary.values()
    )
    header = [
        "algorithm",
        "seeds",
        "rollouts to threshold",
        "minutes to threshold",
        "rollouts to consistent success",
        "minutes to consistent success",
        "reached",
    ]
    header += (
        [
            f"rollouts over {FORCE_LIMIT:g} N before threshold",
            f"rollouts arriving faster than {HONEST_IMPACT_SPEED * 1e3:g} mm/s before threshold",
            "median peak force per rollout before threshold (N)",
        ]
        if safety_columns
        else []
    )
    lines = [
        f"Time to {first.metric} >= {first.threshold:g} (budget {first.budget} rollouts; median [min–max] "
        "over seeds, > x: not reached within the run, a lower bound)",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for s in summary.values():
        reached = f"{s.reached}/{len(s.seeds)}" + (f" ({s.incomplete} shorter than the budget)" if s.incomplete else "")
        cells = [
            s.label,
            str(len(s.seeds)),
            str(s.rollouts_to_threshold),
            str(s.minutes_to_threshold),
            str(s.rollouts_to_consistent),
            str(s.minutes_to_consistent),
            reached,
        ]
        if safety_columns:
            cells += [
                "n/a" if s.over_force_to_threshold is None else str(s.over_force_to_threshold),
                "n/a" if s.hard_impacts_to_threshold is None else str(s.hard_impacts_to_threshold),
                "n/a" if s.median_peak_force is None else f"{s.median_peak_force:.0f}",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    ratio = ratio_line(summary)
    if ratio:
        lines += ["", ratio]
    safety = safety_ratio_line(summary)
    if safety:
        lines += ["", safety]
    if paper:
        lines += [
            "",
            "Paper's Table I (Fan, Luo, Tomizuka, ICRA 2019; Lego 2x2, 90 % success, GTX 1070 desktop), for reference:",
            "",
            "| algorithm (paper) | rollouts | minutes |",
            "|---|---|---|",
        ]
        lines += [f"| {name} | {rollouts} | {minutes:g} |" for name, (rollouts, minutes) in PAPER_TABLE1.items()]
    return "\n".join(lines) + "\n"
