# The summary of this directory's README: python summarize.py sweep/
"""Per run of a robot-protocol sweep: the first evaluation at >= 90 %, the first of two in a row (the demo's rule),
the evaluation from which every later one stays >= 90 %, the simulated robot time to the two in a row (rollouts x
episode length), the wall time, and the force: rollouts whose peak wrist force passed the 150 N stop before it; for
guided-DDPG, below the table, the supervisor's final samples seated per epoch and the epochs whose Q^to was skipped."""
import json, statistics, sys
from pathlib import Path
from gddpg.experiments.analysis import consistent_reaching, first_reaching
from gddpg.experiments.runs import find_runs, read_rows
from gddpg.sim.env import FORCE_LIMIT
from gddpg.sim.options import EnvOptions

sweep = Path(sys.argv[1])
options = EnvOptions(**json.loads((sweep / "sweep.json").read_text())["env_options"])
episode_s = options.horizon * options.control_dt
print(f"episode {options.horizon} steps x {options.control_dt} s = {episode_s:g} s of robot time; stop at {FORCE_LIMIT:g} N")
print("| run | seed | rollouts run | first >= 0.9 | two in a row >= 0.9 | robot time there | stays >= 0.9 from | wall min there | rollouts > 150 N before | median peak force before |")
print("|---|---|---|---|---|---|---|---|---|---|")
notes = []
for label, dirs in find_runs(sweep).items():
    for d in dirs:
        rows = read_rows(d)
        ev = [(int(r["rollout"]), float(r["eval_success"]), float(r["wall_time"])) for r in rows if r["eval_success"]]
        first, _ = first_reaching(rows, 0.9)
        stays, _ = consistent_reaching(rows, 0.9)
        pair = next(((n, w) for (_, s0, _), (n, s, w) in zip(ev, ev[1:]) if s0 >= 0.9 and s >= 0.9), None)
        until = pair[0] if pair else int(rows[-1]["rollout"])
        force = [float(r["peak_force"]) for r in rows if int(r["rollout"]) <= until and r["peak_force"]]
        over = sum(f > FORCE_LIMIT for f in force)
        fmt = lambda v: "-" if v is None else str(v)
        there = f"{pair[0]}" if pair else f"> {until}"
        hours = f"{pair[0] * episode_s / 3600:.2f} h" if pair else f"> {until * episode_s / 3600:.2f} h"
        wall = f"{pair[1] / 60:.1f}" if pair else f"> {float(rows[-1]['wall_time']) / 60:.1f}"
        finals = [r for r in rows if r.get("phase") == "final" and r["trajopt_success"] != ""]
        if finals:
            seated = " ".join(f"{float(r['trajopt_success']):.1f}" for r in finals)
            notes.append(f"{label} seed {d.name[4:]}: final samples seated per epoch {seated}; "
                         f"Q^to skipped in {sum(bool(r['supervision_error']) for r in finals)} of {len(finals)} epochs")
        print(f"| {label} | {d.name[4:]} | {len(rows)} | {fmt(first)} | {there} | {hours} | {fmt(stays)} | {wall} | {over} of {len(force)} | {statistics.median(force):.0f} N |")
for line in notes:
    print(line)
