"""Sweep analysis and the paper's figures: known answers on hand-written progress.csv files."""

import csv
import json
import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from gddpg.cli import main  # noqa: E402
from gddpg.commands.plot import sweep_setting  # noqa: E402
from gddpg.experiments.analysis import consistent_reaching, first_reaching, summarize, table1_markdown  # noqa: E402
from gddpg.experiments.plots import figure_runs, plot_figure  # noqa: E402
from gddpg.experiments.runs import find_runs, read_rows  # noqa: E402

COLUMNS = ["rollout", "env_steps", "wall_time", "return", "success", "eval_return", "eval_success"]


def _rows(evals: dict[int, float], last: int, seconds_per_rollout: float = 6.0) -> list[dict[str, str]]:
    """progress.csv rows 1..last, with eval_success filled in at the rollouts in ``evals``."""
    return [
        {
            "rollout": str(r),
            "env_steps": str(150 * r),
            "wall_time": str(seconds_per_rollout * r),
            "return": "-1.0",
            "success": "0",
            "eval_return": "-1.0" if r in evals else "",
            "eval_success": str(evals[r]) if r in evals else "",
        }
        for r in range(1, last + 1)
    ]


def _write(run, rows):
    run.mkdir(parents=True)
    with open(run / "progress.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return run


def test_first_and_consistent_reaching():
    steady = _rows({10: 0.2, 20: 0.9, 30: 1.0, 40: 0.9}, 40)
    assert first_reaching(steady, 0.9) == (20, 120.0)
    assert consistent_reaching(steady, 0.9) == (20, 120.0)
    # reaches at 20, dips at 30, recovers from 40: consistent only from 40
    dip = _rows({10: 0.2, 20: 0.9, 30: 0.5, 40: 1.0, 50: 0.9}, 50)
    assert first_reaching(dip, 0.9) == (20, 120.0)
    assert consistent_reaching(dip, 0.9) == (40, 240.0)
    # reaches then collapses for good: never consistent
    collapse = _rows({10: 0.9, 20: 1.0, 30: 0.0}, 30)
    assert first_reaching(collapse, 0.9) == (10, 60.0)
    assert consistent_reaching(collapse, 0.9) == (None, None)
    assert first_reaching(collapse, 1.01) == consistent_reaching([], 0.9) == (None, None)


def _sweep(tmp_path, hits: dict[str, list[int | None]], budget: int = 600, every: int = 100):
    """A sweep dir: per label and seed, eval_success 1.0 from the hit rollout on (0.0 before; never when None)."""
    for label, seeds in hits.items():
        for k, hit in enumerate(seeds):
            evals = {r: (1.0 if hit is not None and r >= hit else 0.0) for r in range(every, budget + 1, every)}
            _write(tmp_path / label / f"seed{k}", _rows(evals, budget))
    return find_runs(tmp_path)


def test_summarize_counts_unreached_seeds_beyond_the_budget(tmp_path):
    runs = _sweep(tmp_path, {"guided-ddpg": [100, 200, None], "ddpg": [300, None, None]})
    assert list(runs) == ["guided-ddpg", "ddpg"] and [d.name for d in runs["ddpg"]] == ["seed0", "seed1", "seed2"]
    s = summarize(runs, 0.9, 600)
    g, d = s["guided-ddpg"], s["ddpg"]
    assert g.rollouts_to_threshold.median == 200 and not g.rollouts_to_threshold.median_beyond
    assert str(g.rollouts_to_threshold) == "200 [100–> 600]"
    assert str(g.minutes_to_threshold) == "20 [10–> 60]"  # 6 s per rollout; unreached: beyond its 60 minutes
    assert g.reached == 2 and g.incomplete == 0
    assert d.rollouts_to_threshold.median_beyond and str(d.rollouts_to_threshold) == "> 600 [300–> 600]"
    assert [x.rollouts_to_consistent for x in g.seeds] == [100, 200, None]
    md = table1_markdown(s)
    assert "| guided-ddpg | 3 | 200 [100–> 600] | 20 [10–> 60] | 200 [100–> 600] | 20 [10–> 60] | 2/3 |" in md
    assert "| ddpg | 3 | > 600 [300–> 600] |" in md and "| 1/3 |" in md
    assert "ratio ddpg / guided-ddpg median rollouts to threshold: >= 3.00" in md
    assert all(x in md for x in ("Paper's Table I", "1500", "7000", "37.3", "83"))
    assert "Paper" not in table1_markdown(s, paper=False)


def test_a_run_cut_off_early_is_bounded_by_the_rollouts_it_ran(tmp_path):
    # two seeds reached at 300 and 400; the third stopped unreached at rollout 200 of the 600 budget
    _write(tmp_path / "sac" / "seed0", _rows({100: 0.0, 200: 0.0, 300: 1.0}, 600))
    _write(tmp_path / "sac" / "seed1", _rows({100: 0.0, 400: 1.0}, 600))
    _write(tmp_path / "sac" / "seed2", _rows({100: 0.0, 200: 0.0}, 200))
    s = summarize(find_runs(tmp_path), 0.9, 600)["sac"]
    # the true values are (300, 400, > 200): median >= 300, min > 200, max >= 400
    assert s.incomplete == 1 and s.seeds[2].rollouts_run == 200
    assert str(s.rollouts_to_threshold) == "> 300 [> 200–> 400]"
    assert s.rollouts_to_threshold.median == 300 and s.rollouts_to_threshold.median_beyond
    assert str(s.minutes_to_threshold) == "> 30 [> 20–> 40]"  # 6 s per rollout: the cut-off run ran 20 minutes


def test_summarize_exact_ratio_and_consistency_after_a_collapse(tmp_path):
    _write(tmp_path / "ddpg" / "seed0", _rows({100: 1.0, 200: 0.0, 300: 1.0, 400: 1.0}, 400))
    _write(tmp_path / "guided-ddpg" / "seed0", _rows({100: 1.0, 200: 1.0, 300: 1.0, 400: 1.0}, 400))
    s = summarize(find_runs(tmp_path), 0.9, 400)
    assert s["ddpg"].rollouts_to_threshold.median == 100 and s["ddpg"].rollouts_to_consistent.median == 300
    assert "ratio ddpg / guided-ddpg median rollouts to threshold: 1.00" in table1_markdown(s)


def test_safety_columns_count_force_crossings_and_hard_impacts_before_the_threshold(tmp_path):
    def safe_rows(evals, last, hard_until, force):
        rows = _rows(evals, last)
        for r in rows:  # every rollout crossed the speed limit first; the first ``hard_until`` arrived at 0.1 m/s
            n = int(r["rollout"])
            r["protective_stop"] = "speed_limit"
            r["peak_force"] = str(force(n))
            r["impact_speed"] = "0.1" if n <= hard_until else ("0.01" if n % 2 else "")  # blank: touched nothing
        return rows

    def write(run, rows, columns=("protective_stop", "peak_force", "impact_speed")):
        run.mkdir(parents=True)
        with open(run / "progress.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=[*COLUMNS, *columns], extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)

    # guided-DDPG reaches at 100, its rollouts 51-100 over 150 N (100 + r); DDPG reaches at 300 after 300 rollouts at
    # 1000 N, and a second DDPG seed never reaches in 400 rollouts, all 400 at 3000 N (a lower bound)
    write(tmp_path / "guided-ddpg" / "seed0", safe_rows({100: 1.0}, 400, 10, lambda r: 100 + r))
    write(tmp_path / "ddpg" / "seed0", safe_rows({300: 1.0}, 400, 200, lambda r: 1000.0))
    write(tmp_path / "ddpg" / "seed1", safe_rows({100: 0.0}, 400, 400, lambda r: 3000.0))
    s = summarize(find_runs(tmp_path), 0.9, 400)
    g, d = s["guided-ddpg"], s["ddpg"]
    assert [x.over_force_to_threshold for x in g.seeds] == [50] and [x.over_force_to_threshold for x in d.seeds] == [
        300,
        400,
    ]
    assert [x.hard_impacts_to_threshold for x in g.seeds] == [10]  # 0.01 m/s is under the honest 15 mm/s
    assert [x.hard_impacts_to_threshold for x in d.seeds] == [200, 400]
    assert g.seeds[0].median_peak_force == 150.5  # median of 101..200: the rollouts up to the threshold (1..100)
    assert d.median_peak_force == 2000.0  # median over seeds of 1000 and 3000
    assert str(d.over_force_to_threshold) == "> 350 [300–> 400]"
    md = table1_markdown(s)
    assert (
        "| 1/1 | 50 [50–50] | 10 [10–10] | 150 |" in md
        and "| 1/2 | > 350 [300–> 400] | > 300 [200–> 400] | 2000 |" in md
    )
    assert "ratio ddpg / guided-ddpg median rollouts over 150 N before the threshold: >= 7.00" in md
    # a log without impact_speed: its count is n/a, the force count stays
    write(tmp_path / "older" / "ddpg" / "seed0", safe_rows({300: 1.0}, 400, 0, lambda r: 1000.0), ("peak_force",))
    older = summarize(find_runs(tmp_path / "older"), 0.9, 400)["ddpg"]
    assert older.over_force_to_threshold.median == 300 and older.hard_impacts_to_threshold is None
    assert "| 1/1 | 300 [300–300] | n/a | 1000 |" in table1_markdown({"ddpg": older})
    # logs from before the safety columns: n/a, no ratio line
    old = summarize(_sweep(tmp_path / "old", {"ddpg": [100], "guided-ddpg": [100]}), 0.9, 600)
    assert old["ddpg"].over_force_to_threshold is None and "median rollouts over 150 N" not in table1_markdown(old)
    assert "| ddpg | 1 | 100 [100–100] | 10 [10–10] | 100 [100–100] | 10 [10–10] | 1/1 |\n" in table1_markdown(
        old
    )  # and no safety columns


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_plot_figure_picks_the_figures_labels_in_order(tmp_path):
    labels = ["ddpg", "td3", "guided-ddpg", "no-actor-guidance", "guided-ddpg:c=10", "sac-extra"]
    runs = _sweep(tmp_path, {label: [100, 200] for label in labels}, budget=300)
    with pytest.warns(UserWarning, match="w/o critic guidance.*DDPG \\+ supervision in replay"):
        ax = plot_figure(runs, "fig5", task="lego-2x2")
    assert _legend(ax) == [
        "guided-DDPG (2 seeds)",
        "w/o policy guidance (2 seeds)",
        "DDPG (2 seeds)",
        "success threshold 0.9",
    ]
    assert ax.get_title() == "Fig. 5: supervision variants (lego-2x2, 2 seeds)"
    with pytest.warns(UserWarning, match="c = 100"):
        assert _legend(plot_figure(runs, "fig6a"))[:2] == ["c = 1 (2 seeds)", "c = 10 (2 seeds)"]
    with pytest.warns(UserWarning, match="SAC"):
        assert _legend(plot_figure(runs, "fig6b", threshold=None)) == [
            "guided-DDPG (2 seeds)",
            "DDPG (2 seeds)",
            "TD3 (2 seeds)",
        ]
    # SAC at the paper's reward scale 10 is the SAC curve where both scales ran
    both = {"sac": runs["ddpg"], "sac:reward_scale=10.0": runs["td3"]}
    assert figure_runs(both, "fig6b")[1] == {"sac:reward_scale=10.0": "SAC"} and figure_runs(
        {"sac": runs["ddpg"]}, "fig6b"
    )[1] == {"sac": "SAC"}
    with pytest.raises(
        ValueError,
        match=r"fig6a shows guided-ddpg:c=1 or guided-ddpg, guided-ddpg:c=10, guided-ddpg:c=100; .* found \(ddpg\)",
    ):
        plot_figure({"ddpg": runs["ddpg"]}, "fig6a")
    plt.close("all")


def test_cli_writes_the_figure_png_and_table1(tmp_path, capsys):
    _sweep(
        tmp_path, {"guided-ddpg": [100, 200], "ddpg": [None, 300], "td3": [None, None], "sac": [300, None]}, budget=300
    )
    (tmp_path / "sweep.json").write_text(
        json.dumps({"task": "ujoint", "algos": ["guided-ddpg", "ddpg", "td3", "sac"], "seeds": 2, "rollouts": 300})
    )
    assert main(["plot", str(tmp_path), "--figure", "fig6c"]) == 0
    assert (tmp_path / "fig6c.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", str(tmp_path), "--figure", "table1", "--out", str(tmp_path / "t" / "t1.md")]) == 0
    printed = capsys.readouterr().out
    assert "| ddpg | 2 | > 300 [300–> 300] |" in printed  # budget from sweep.json
    assert (tmp_path / "t" / "t1.md").read_text() in printed
    # figure titles name the env options the sweep ran with
    assert (
        sweep_setting({"task": "lego-2x2", "env_options": {"torque_scale": 0.01, "start_radius": 0.005}})
        == "lego-2x2, torque_scale=0.01, start_radius=0.005"
    )
    assert sweep_setting({"task": "ujoint"}) == "ujoint" and sweep_setting({}) is None
    capsys.readouterr()
    assert main(["plot", str(tmp_path), "--figure", "table1", "--budget", "0"]) == 2
    assert "--budget must be an integer >= 1 (rollouts per run); got 0" in capsys.readouterr().err
    assert main(["plot", str(tmp_path), "--figure", "fig5", "--metric", "eval_sucess"]) == 2
    assert re.search(
        "gddpg plot: error: --metric 'eval_sucess' is not a progress.csv column.*columns: env_steps",
        capsys.readouterr().err,
    )
    with pytest.raises(SystemExit):  # argparse lists the five choices
        main(["plot", str(tmp_path), "--figure", "fig7"])
    (tmp_path / "empty").mkdir()
    assert main(["plot", str(tmp_path / "empty"), "--figure", "table1"]) == 2
    assert "no runs in" in capsys.readouterr().err
    assert read_rows(tmp_path / "empty") == []


def test_a_run_set_names_runs_from_several_sweeps(tmp_path, capsys):
    # two sweeps, each with one seed; the run set puts them side by side under labels of its own
    _write(tmp_path / "a" / "guided-ddpg@normalize_critic_action=true" / "seed0", _rows({100: 0.0, 200: 1.0}, 300))
    _write(tmp_path / "b" / "guided-ddpg@normalize_critic_action=true" / "seed1", _rows({100: 1.0}, 300))
    _write(tmp_path / "b" / "ddpg" / "seed1", _rows({100: 0.0, 300: 1.0}, 300))
    figs = tmp_path / "figs"
    figs.mkdir()
    spec = {
        "task": "lego-2x2",
        "rollouts": 300,
        "runs": {
            "ddpg": ["../b/ddpg/seed1"],
            "guided-ddpg": [
                "../a/guided-ddpg@normalize_critic_action=true/seed0",
                "../b/guided-ddpg@normalize_critic_action=true/seed1",
            ],
        },
    }
    (figs / "runs.json").write_text(json.dumps(spec))
    runs = find_runs(figs)
    assert list(runs) == ["guided-ddpg", "ddpg"]  # a sweep's label order, not the file's
    assert [p.parent.parent.name for p in runs["guided-ddpg"]] == ["a", "b"]  # seeds in the listed order
    s = summarize(runs, 0.9, 300)
    assert [x.rollouts_to_threshold for x in s["guided-ddpg"].seeds] == [200, 100] and s[
        "ddpg"
    ].rollouts_to_threshold.median == 300
    # the CLI reads the set's settings as a sweep.json's (the budget) and writes beside it
    assert main(["plot", str(figs), "--figure", "table1"]) == 0
    assert (
        "budget 300 rollouts" in (figs / "table1.md").read_text()
        and "ratio ddpg / guided-ddpg median rollouts to threshold: 2.00" in capsys.readouterr().out
    )
    (figs / "other.json").write_text(json.dumps(spec))
    with pytest.warns(UserWarning, match="no runs for TD3"):
        assert main(["plot", str(figs / "other.json"), "--figure", "fig6b"]) == 0 and (figs / "fig6b.png").is_file()
    # bad run sets: named in the error, with the path that is missing
    for bad, match in (
        ("{", "is not valid JSON"),
        (json.dumps({"runs": {"ddpg": []}}), 'needs "runs"'),
        (
            json.dumps({"runs": {"ddpg": ["../b/ddpg/seed7"]}}),
            r"'ddpg' names '../b/ddpg/seed7', which hold no progress.csv",
        ),
    ):
        (figs / "bad.json").write_text(bad)
        with pytest.raises(ValueError, match=match):
            find_runs(figs / "bad.json")
    plt.close("all")


def test_a_run_longer_than_the_budget_is_measured_within_it(tmp_path):
    # extended past the budget and reaching only after it: unreached within the budget, and bounded by the budget
    _write(tmp_path / "ddpg" / "seed0", _rows({100: 0.0, 200: 0.0, 300: 1.0}, 300))
    s = summarize(find_runs(tmp_path), 0.9, 200)["ddpg"]
    assert (
        s.reached == 0
        and str(s.rollouts_to_threshold) == "> 200 [> 200–> 200]"
        and s.seeds[0].rollouts_run == 200
        and s.incomplete == 0
    )
    assert summarize(find_runs(tmp_path), 0.9, 300)["ddpg"].rollouts_to_threshold.median == 300
    # its figure stops at the budget too
    with pytest.warns(UserWarning):
        line = plot_figure(find_runs(tmp_path), "fig6b", budget=200).get_lines()[0]
    assert list(line.get_xdata()) == [100, 200]
    plt.close("all")
