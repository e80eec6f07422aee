#!/bin/bash
# Copy the sweeps' logs (not their checkpoints) from runs/ into results/, then draw every figure and table
# and run the adaptability study. Run from the repository root after the sweeps of results/README.md.
set -euo pipefail
PY=${PY:-.venv/bin/python}
export OPENBLAS_NUM_THREADS=1

# runs/<sweep> -> results/<sweep>-gentle: these are the gentle regime's sweeps (torque_scale=0.01)
for name in lego-2x2 ujoint lego-2x2-r5mm; do
    [ -d "runs/$name" ] || continue
    (cd "runs/$name" && find . \( -name progress.csv -o -name sweep.json \)) | while read -r f; do
        mkdir -p "results/$name-gentle/$(dirname "$f")"
        cp "runs/$name/$f" "results/$name-gentle/$f"
    done
done

# A figure none of whose runs were made (e.g. fig6a without the c runs) is reported and skipped.
for fig in fig5 fig6a fig6b table1; do $PY -m gddpg plot results/lego-2x2-gentle --figure $fig || echo "skipped $fig"; done
for fig in fig6c table1; do $PY -m gddpg plot results/ujoint-gentle --figure $fig || echo "skipped ujoint $fig"; done
# the harder start (5 mm radius): guided-DDPG and DDPG only
[ -d results/lego-2x2-r5mm-gentle ] && for fig in fig6b table1; do $PY -m gddpg plot results/lego-2x2-r5mm-gentle --figure $fig || echo "skipped r5mm $fig"; done

# ADAPT=0 skips the adaptability study (4 min on 2 busy cores) when only the logs and figures are refreshed.
[ "${ADAPT:-1}" = 1 ] || exit 0

# The adaptability study needs a policy that inserts: the guided-ddpg seed with the best evaluation
# (ties: the earlier evaluation, then the lower seed); if no guided-ddpg seed ever evaluated at 0.9 or
# more, the best run of any label, by the same rule. Its best.pt is shipped without the replay buffer.
POLICY=$($PY - <<'PY'
from gddpg.experiments.runs import find_runs, read_rows

def best(dirs):
    scored = []
    for d in dirs:
        evals = [(float(r["eval_success"]), -int(r["rollout"])) for r in read_rows(d) if r.get("eval_success")]
        if evals:
            scored.append((*max(evals), -int(d.name[4:]), d))
    return max(scored, key=lambda s: s[:3], default=None)

runs = find_runs("runs/lego-2x2")
choice = best(runs.get("guided-ddpg", []))
if choice is None or choice[0] < 0.9:
    choice = max((b for b in (best(dirs) for dirs in runs.values()) if b), key=lambda s: s[:3])
print(f"{choice[3]}/best.pt")
PY
)
echo "adaptability policy: $POLICY"
$PY -c "from gddpg.rl.checkpoint import export_policy; export_policy('$POLICY', 'results/lego-2x2-gentle/adapt_policy.pt')"
echo "$POLICY" > results/lego-2x2-gentle/adapt_policy.source
$PY -m gddpg adapt results/lego-2x2-gentle/adapt_policy.pt --episodes 20 --no-progress --out results/lego-2x2-gentle/adapt.md
