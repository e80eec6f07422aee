#!/bin/bash
# Redraw every figure and table of the full-torque results (results/lego-2x2-paper/, results/ujoint-paper/,
# results/lego-2x2-torque0.05/) from the shipped progress.csv logs. A directory holding runs.json (or a
# named .json) is a run set: it names each label's seed directories from several sweeps, so a figure over
# runs from different commits needs no copies or links. Run from the repository root; about a minute.
set -euo pipefail
PY=${PY:-.venv/bin/python}
export OPENBLAS_NUM_THREADS=1 PYTHONWARNINGS=ignore::UserWarning  # the warnings name the labels a figure lacks (e.g. TD3 in Table I's Fig. 6b)
plot() { $PY -m gddpg plot "$@" > /dev/null; }
# TABLES_ONLY=1 writes the tables only (tests/test_shipped_results.py checks them against the shipped ones)
fig() { [ "${TABLES_ONLY:-0}" = 1 ] || plot "$@"; }

P=results/lego-2x2-paper
# Table I at the issue's 3000-rollout budget, and Fig. 6b with TD3 and SAC
for set in $P/table1-3000 $P/fig6b; do
    plot $set --figure table1
    fig $set --figure fig6b
    fig $set --figure fig6b --metric peak_force --out $set/peak_force.png
done
# today's defaults against the tuned DDPG, and against DDPG's defaults at the budget of then
plot $P/decide/tuned_ddpg.json --figure table1 --out $P/decide/table1_tuned_ddpg.md
fig $P/decide/tuned_ddpg.json --figure fig6b --out $P/decide/fig6b_tuned_ddpg.png
fig $P/decide/tuned_ddpg.json --figure fig6b --metric peak_force --out $P/decide/peak_force_tuned_ddpg.png
plot $P/decide/defaults.json --figure table1 --out $P/decide/table1_defaults.md
# the bounded actor without the normalized critic, against DDPG's defaults
plot $P/bound-clip --figure table1
fig $P/bound-clip --figure fig6b
fig $P/bound-clip --figure fig6b --metric peak_force --out $P/bound-clip/peak_force.png
# guided-DDPG's seed 0 drawn again here and run to the issue's 3000 rollouts: does it stay at 90 %?
plot $P/guided-3000 --figure table1
fig $P/guided-3000 --figure fig6b
# Fig. 5 and Fig. 6a at today's defaults
fig $P/fig5 --figure fig5
plot $P/fig5 --figure table1 --out $P/fig5/table.md
fig $P/fig5-1500 --figure fig5  # at the issue's 1500 rollouts, the unreached seeds rerun
plot $P/fig5-1500 --figure table1 --out $P/fig5-1500/table.md
fig $P/fig6a-defaults --figure fig6a
plot $P/fig6a-defaults --figure table1 --out $P/fig6a-defaults/table.md
# the earlier unbounded defaults (sweep directories of their own)
fig $P/guided-ddpg --figure fig6b
fig $P/guided-ddpg --figure fig6b --metric peak_force --out $P/guided-ddpg/peak_force.png
plot $P/seed2 --figure table1
fig $P/seed2 --figure fig6b --metric peak_force --out $P/seed2/peak_force.png
# Fig. 6c, the U-joint
dir=results/ujoint-paper
plot $dir --figure table1
fig $dir --figure fig6c
fig $dir --figure fig6c --metric peak_force --out $dir/peak_force.png
# the narrower torque range
dir=results/lego-2x2-torque0.05
plot $dir --figure table1
fig $dir --figure fig6b
fig $dir --figure fig6b --metric peak_force --out $dir/peak_force.png
echo "redrawn: the full-torque tables$([ "${TABLES_ONLY:-0}" = 1 ] || echo " and figures")"
