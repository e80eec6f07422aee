# The summary of this directory's README: python summarize.py baseline/*/seed0 residual/*/seed0 residual-mc/*/seed0
"""Per run: first 90 %, consistent 90 %, evaluations >= 0.9 / at 0.0 after the first 90 %, last evaluation,
supervision skipped / final samples seated per epoch, median peak force before the first 90 %, critic targets > 0,
actor rows where eq. (15)'s lower-bound term acted (critic_supervision > 0)."""
import csv, sys, statistics
from gddpg.experiments.analysis import consistent_reaching, first_reaching
from gddpg.experiments.runs import read_rows
for d in sys.argv[1:]:
    rows = read_rows(d)
    first, _ = first_reaching(rows, 0.9)
    cons, _ = consistent_reaching(rows, 0.9)
    ev = [(int(r["rollout"]), float(r["eval_success"])) for r in rows if r["eval_success"]]
    after = [s for n, s in ev if first is not None and n > first]
    finals = [r for r in rows if r["phase"] == "final" and r["trajopt_success"] != ""]
    skipped = sum(bool(r["supervision_error"]) for r in finals)
    seated = [float(r["trajopt_success"]) for r in finals]
    pf = [float(r["peak_force"]) for r in rows if first is not None and int(r["rollout"]) <= first and r["peak_force"]]
    qt = [float(r["q_target"]) for r in rows if r["q_target"]]
    cs = [float(r["critic_supervision"]) for r in rows if r["phase"] == "ddpg" and r["critic_supervision"]]
    print(f"{d}: {len(rows)} rollouts; first 90 % at {first}; consistent from {cons}; after the first 90 %: {sum(s >= 0.9 for s in after)} of {len(after)} evaluations >= 0.9, {sum(s == 0.0 for s in after)} at 0.0; last evaluation {ev[-1][1]:.1f} (rollout {ev[-1][0]})")
    print(f"   epochs {len(finals)}: supervision skipped in {skipped}; final samples seated per epoch {' '.join(f'{s:.1f}' for s in seated)} (median from epoch 1: {statistics.median(seated[1:]) if len(seated) > 1 else float('nan'):.2f})")
    print(f"   median peak force before the first 90 %: {statistics.median(pf) if pf else float('nan'):.0f} N; rows with a mean critic target > 0: {sum(q > 0 for q in qt)} of {len(qt)}; actor rows where the critic's lower bound acted: {sum(c > 0 for c in cs)} of {len(cs)}")
