"""Learning-curve helpers and the Table I measurement read CSV logs correctly (known answers on written files)."""

import csv

import numpy as np
import pytest

from gddpg.experiments.analysis import first_reaching
from gddpg.experiments.plots import load_progress, plot_learning_curves


def _write(run, rows):
    run.mkdir()
    with open(run / "progress.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["rollout", "wall_time", "eval_success", "phase"])
        w.writerows(rows)


def test_first_reaching_and_load_progress(tmp_path):
    _write(
        tmp_path / "a",
        [
            [1, 1.0, "", "ddpg"],
            [2, 2.0, 0.5, "ddpg"],
            [3, 3.0, "", "ddpg"],
            [4, 4.0, 0.9, "ddpg"],
            [5, 5.0, 1.0, "ddpg"],
        ],
    )
    p = load_progress(tmp_path / "a")
    np.testing.assert_array_equal(p["rollout"], [1, 2, 3, 4, 5])
    assert np.isnan(p["eval_success"][0]) and p["eval_success"][3] == 0.9
    assert list(p["phase"]) == ["ddpg"] * 5  # text columns stay text
    with open(tmp_path / "a" / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert first_reaching(rows, 0.9) == (4, 4.0)
    assert first_reaching(rows, 0.95) == (5, 5.0)
    assert first_reaching(rows[:4], 0.95) == (None, None)


def test_learning_curve_is_the_mean_over_seeds_with_the_min_max_band(tmp_path):
    _write(tmp_path / "s0", [[10, 1.0, 0.0, "ddpg"], [20, 2.0, 1.0, "ddpg"]])
    _write(tmp_path / "s1", [[10, 1.0, 0.5, "ddpg"], [20, 2.0, 0.5, "ddpg"]])
    ax = plot_learning_curves({"algo": [tmp_path / "s0", tmp_path / "s1"]}, threshold=0.9)
    line = ax.get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), [10, 20])
    np.testing.assert_allclose(line.get_ydata(), [0.25, 0.75])
    band = ax.collections[0].get_paths()[0].vertices
    assert band[:, 1].min() == 0.0 and band[:, 1].max() == 1.0
    assert any(np.allclose(other.get_ydata(), 0.9) for other in ax.get_lines()[1:])  # the threshold line
    # a seed that stopped at 20 is not carried on: at 30 and 40 the curve is the longer seed's alone
    _write(
        tmp_path / "s2",
        [[10, 1.0, 1.0, "ddpg"], [20, 2.0, 1.0, "ddpg"], [30, 3.0, 0.0, "ddpg"], [40, 4.0, 0.2, "ddpg"]],
    )
    ax = plot_learning_curves({"algo": [tmp_path / "s0", tmp_path / "s2"]}, threshold=None)
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), [0.5, 1.0, 0.0, 0.2])


def test_bench_updates_times_each_algorithm_and_bad_input_names_the_option(capsys):
    from gddpg.cli import main

    assert main(["bench", "updates", "--", "--updates", "2", "--repeats", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line for line in out[1:-1]}
    assert list(rows) == ["ddpg", "guided-ddpg", "td3", "sac"]
    assert "x1.00 of ddpg" in rows["ddpg"] and "(batch 64, hidden (400, 300))" in rows["ddpg"]
    assert "(batch 256," in rows["td3"] and "+ N_to 64" in rows["guided-ddpg"]  # the defaults the timings belong to
    assert out[-1].startswith("td3_over_ddpg ")
    assert main(["bench", "updates", "--", "--algos", "ddpg,foo"]) == 2
    assert "gddpg bench: error: --algos: 'foo' is not one of ddpg, guided-ddpg, td3, sac" in capsys.readouterr().err
    assert main(["bench", "supervisor", "--", "--init-var", "0"]) == 2
    assert "--init-var must be in (0, 10]" in capsys.readouterr().err
    assert main(["bench", "actor", "--", "--bc-steps", "0"]) == 2
    assert "--bc-steps must be an integer >= 1; got 0" in capsys.readouterr().err


def test_unseated_ends_bands_rollouts_by_the_match_they_stopped_at():
    from gddpg.benchmarks.supervisor import unseated_ends
    from gddpg.sim.tasks import ujoint

    g = ujoint(1e-4)  # matches at 0 and 8 mm, seated at 14 mm
    assert g.stages == (0.0, 0.008) and g.depth == 0.014
    depths = [-0.002, 0.0004, 0.003, 0.0081, 0.0079, 0.012, 0.0125]
    lateral = [5e-3, 4e-3, 1e-3, 2e-3, 1e-3, 1e-4, 2e-4]
    ends = unseated_ends(
        [{"insertion_depth": d, "lateral_error": e} for d, e in zip(depths, lateral)], g.stages, g.depth
    )
    assert [(name, n) for name, n, _ in ends] == [
        ("at or above match 1 (0 mm)", 2),
        ("between matches 1 and 2", 1),
        ("at match 2 (8 mm)", 2),
        ("past match 2, short of 14 mm", 2),
    ]
    assert [m["lateral_error"] for _, _, m in ends] == pytest.approx([4.5e-3, 1e-3, 1.5e-3, 1.5e-4])
    # one match at the opening when a task has no stages (the Lego bricks); any info key gets its median
    lego = unseated_ends(
        [{"insertion_depth": -1e-3, "lateral_error": 2e-3, "contact_force": 3.0}], (), 0.006, keys=("contact_force",)
    )
    assert [(name, n) for name, n, _ in lego] == [("at or above match 1 (0 mm)", 1), ("past match 1, short of 6 mm", 0)]
    assert lego[0][2] == {"contact_force": 3.0} and np.isnan(lego[1][2]["contact_force"])


def test_end_descent_reads_the_cost_points_heights():
    """A part whose three points fall 1 mm per step descends 5 mm in 5 steps; one at rest does not."""
    from gddpg.benchmarks.supervisor import end_descent
    from gddpg.sim.layout import STATE_DIM, STATE_POINT_ERRORS

    states = np.zeros((20, STATE_DIM))
    heights = np.linspace(0.019, 0.0, 20)[:, None]  # 1 mm a step down to the target
    states[:, STATE_POINT_ERRORS] = np.hstack([np.full((20, 2), 0.3), heights] * 3)  # x, y off (ignored), z per point
    assert end_descent(states, 5) == pytest.approx(0.005)
    states[-8:, STATE_POINT_ERRORS.start + 2 : STATE_POINT_ERRORS.stop : 3] = (
        0.004  # jammed 4 mm short for the last 8 steps
    )
    assert end_descent(states, 5) == pytest.approx(0.0)
