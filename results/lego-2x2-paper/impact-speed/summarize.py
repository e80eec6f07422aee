# The summary of this directory's README: python summarize.py .
"""Per run: the first evaluation at >= 90 %, the safety counts before it (rollouts over the 150 N stop, arrivals
faster than the contact model's honest 15 mm/s), and the distribution of the rollouts' impact speeds (the fastest
arrival at the fixture or table per rollout) before it and over the whole run."""
import statistics, sys
from gddpg.experiments.analysis import first_reaching, safety_counts
from gddpg.experiments.runs import find_runs, read_rows


def quantiles(values):
    v = sorted(values)
    return [v[min(len(v) - 1, round(p * (len(v) - 1)))] for p in (0.5, 0.95)] + [v[-1]] if v else [float("nan")] * 3


print("| run | seed | first >= 0.9 | rollouts > 150 N before | arrivals > 15 mm/s before | median peak force before |"
      " impact speed before: median / 95th pct / max | the whole run: median / 95th pct / max |")
print("|---|---|---|---|---|---|---|---|")
for label, dirs in find_runs(sys.argv[1]).items():
    for d in dirs:
        rows = read_rows(d)
        first, _ = first_reaching(rows, 0.9)
        s = safety_counts(rows, first)
        before = [float(r["impact_speed"]) for r in rows[: s.counted] if r["impact_speed"]]
        run = [float(r["impact_speed"]) for r in rows if r["impact_speed"]]
        q = lambda v: " / ".join(f"{x * 1e3:.0f}" for x in quantiles(v)) + " mm/s"
        print(f"| {label} | {d.name[4:]} | {first} | {s.over_force} of {s.counted} | {s.hard_impacts} of {len(before)} "
              f"touching | {s.median_peak_force:.0f} N | {q(before)} | {q(run)} |")
