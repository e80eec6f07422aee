# The summary of this directory's README: python summarize.py RUN_DIR [RUN_DIR ...]   (e.g. */*/seed*)
"""Per run: the first evaluation at >= 90 %, the one from which every later one stays >= 90 %, the evaluations
after the first (>= 0.9, at 0.0), the last one, rollouts over 150 N and the median peak force before the first 90 %,
rows whose mean critic target is above 0; for guided-DDPG also, per epoch, whether the supervision was skipped, how
many of the supervisor's final samples seated, and on how many actor rows eq. (15)'s lower bound acted; with
supervisor_check, Q^to(0) against the fresh rollouts' value (q_fresh) per epoch and how many epochs were within 30 %."""
import statistics, sys
from gddpg.experiments.analysis import consistent_reaching, first_reaching, safety_counts
from gddpg.experiments.runs import read_rows

for d in sys.argv[1:]:
    rows = read_rows(d)
    first, _ = first_reaching(rows, 0.9)
    cons, _ = consistent_reaching(rows, 0.9)
    ev = [(int(r["rollout"]), float(r["eval_success"])) for r in rows if r["eval_success"]]
    after = [s for n, s in ev if first is not None and n > first]
    safe = safety_counts(rows, first)
    positive = sum(float(r["q_target"]) > 0 for r in rows if r["q_target"])
    print(f"{d}: {len(rows)} rollouts; first 90 % at {first}; consistent from {cons}; after it {sum(s >= 0.9 for s in after)}"
          f" of {len(after)} evaluations >= 0.9, {sum(s == 0.0 for s in after)} at 0.0; last {ev[-1][1]:.1f}; before it"
          f" {safe.over_force} of {safe.counted} rollouts over 150 N at a median {safe.median_peak_force:.0f} N;"
          f" rows with a critic target > 0: {positive}")
    if "phase" in rows[0]:
        finals = [r for r in rows if r["phase"] == "final" and r["trajopt_success"] != ""]
        actor = [r for r in rows if r["phase"] == "ddpg" and r["critic_supervision"]]
        seated = " ".join(f"{float(r['trajopt_success']):.1f}" for r in finals)
        print(f"   epochs {len(finals)}: supervision skipped in {sum(bool(r['supervision_error']) for r in finals)};"
              f" final samples seated per epoch {seated};"
              f" the lower bound acted on {sum(float(r['critic_supervision']) > 0 for r in actor)} of {len(actor)} actor rows")
        checked = [r for r in finals if r.get("q_fresh")]
        if checked:
            gaps = [abs(float(r["q_to"]) - float(r["q_fresh"])) / abs(float(r["q_fresh"])) for r in checked]
            print(f"   Q^to(0) / fresh value per epoch: "
                  + " ".join(f"{float(r['q_to']):.3g}/{float(r['q_fresh']):.3g}" for r in checked)
                  + f"; within 30 % in {sum(g <= 0.3 for g in gaps)} of {len(gaps)} epochs"
                  f" (skipped ones counted as their Q^to, median gap {statistics.median(gaps):.0%})")
