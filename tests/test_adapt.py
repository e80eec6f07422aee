"""``gddpg adapt`` (paper Sec. IV-B.4): rows in order, the reference equals ``gddpg evaluate``, options reach the env,
bad options are named.
"""

import numpy as np
import pytest

from gddpg.algorithms import load_agent, make_trainer
from gddpg.cli import main
from gddpg.experiments.adapt import AdaptRow, adaptability_table, format_markdown, plot_grid
from gddpg.rl import TrainConfig


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A one-rollout DDPG run on lego-2x2 (10-step episodes): an untrained policy is enough to check the plumbing."""
    out = tmp_path_factory.mktemp("adapt_run")
    make_trainer(
        "ddpg",
        "lego-2x2",
        None,
        TrainConfig(rollouts=1, eval_every=0, eval_episodes=1, progress=False),
        {"horizon": 10},
        out,
    ).train()
    return str(out / "checkpoint.pt")


def _value(text: str, key: str) -> str:
    return next(line for line in text.splitlines() if line.startswith(key)).split()[1]


def test_rows_are_the_requested_conditions_in_order(checkpoint):
    rows = adaptability_table(
        checkpoint, episodes=1, offsets_mm=[0, 3], clearances=[1e-5, 0.0], shapes=["lego-cylinder"]
    )
    assert [(r.study, r.condition, r.task) for r in rows] == [
        ("reference", "lego-2x2 (training: clearance 100 µm, offset radius 0 mm)", "lego-2x2"),
        ("offset", "offset radius 0 mm", "lego-2x2"),
        ("offset", "offset radius 3 mm", "lego-2x2"),
        ("shape", "lego-cylinder", "lego-cylinder"),
        ("clearance", "clearance 10 µm", "lego-2x2"),
        ("clearance", "clearance 0", "lego-2x2"),
    ]
    # The checkpoint's options stay; only the studied one changes.
    assert rows[0].env_options == {"horizon": 10} and rows[3].env_options == {"horizon": 10, "hole_offset": 0.0}
    assert rows[2].env_options == {"horizon": 10, "hole_offset": 0.003} and rows[5].env_options == {
        "horizon": 10,
        "clearance": 0.0,
    }
    assert all(r.episodes == 1 and len(r.final_infos) == 1 and 0.0 <= r.success_rate <= 1.0 for r in rows)


@pytest.mark.parametrize(
    ("drawn", "label"),
    [
        ({"clearance_range": (0.0, 1e-4)}, "clearance 0 to 100 µm"),
        ({"clearance_choices": (0.0, 5e-6, 1e-4)}, "clearance one of 0, 5 µm, 100 µm"),
    ],
)
def test_a_policy_trained_over_ranges_is_measured_at_each_fixed_condition(tmp_path, drawn, label):
    """Trained with a random offset and a drawn clearance: the reference row is that distribution; every other row fixes
    its condition.
    """
    from gddpg.sim.env import make_env

    train_opts = {"horizon": 10, "hole_offset": 0.005, **drawn}
    make_trainer(
        "ddpg",
        "lego-2x2",
        None,
        TrainConfig(rollouts=1, eval_every=0, eval_episodes=1, progress=False),
        train_opts,
        tmp_path,
    ).train()
    rows = adaptability_table(
        str(tmp_path / "checkpoint.pt"), episodes=1, offsets_mm=[2], clearances=[1e-6], shapes=["lego-4x2"], grid=True
    )
    assert rows[0].condition == f"lego-2x2 (training: {label}, offset radius 5 mm)"
    for row, (offset, clearance) in zip(rows[1:], [(0.002, 1e-6), (0.0, 1e-4)], strict=True):
        env = make_env(row.task, **row.env_options).unwrapped
        env.reset(seed=0)
        assert (env.hole_offset, env.clearance) == (offset, clearance), row.condition
        env.close()


def test_reference_row_equals_evaluate(checkpoint, capsys):
    rows = adaptability_table(checkpoint, episodes=2, seed=3, offsets_mm=[], clearances=[], shapes=[])
    assert [r.study for r in rows] == ["reference"]
    assert main(["evaluate", checkpoint, "--episodes", "2", "--seed", "3"]) == 0
    text = capsys.readouterr().out
    assert _value(text, "success_rate") == f"{rows[0].success_rate:.3f}"
    assert _value(text, "mean_insertion_depth_mm") == f"{rows[0].mean_depth_mm:.3f}"
    assert _value(text, "mean_return") == f"{rows[0].mean_return:.6g}"


def test_offset_and_shape_reach_the_env(checkpoint):
    rows = adaptability_table(checkpoint, episodes=4, offsets_mm=[0, 3], clearances=[], shapes=[])
    zero, three = (np.array([np.linalg.norm(f["hole_offset"]) for f in r.final_infos]) for r in rows[1:])
    assert np.all(zero == 0.0)
    assert np.all(three <= 3e-3 + 1e-12) and np.any(three > 0.0)
    # The checkpoint trained with no offset: offset 0 is the training condition, episode for episode.
    assert rows[0].mean_depth_mm == rows[1].mean_depth_mm


@pytest.mark.parametrize(
    "kwargs,words",
    [
        ({"episodes": 0}, ["episodes", ">= 1"]),
        ({"offsets_mm": [9.0]}, ["offsets", "hole_offset", "half-width"]),
        ({"offsets_mm": [-1.0]}, ["offsets", "hole_offset"]),
        ({"clearances": [3e-3]}, ["clearances", "clearance must be a number in [0, 0.002]"]),
        ({"clearances": ["tight"]}, ["clearances must be numbers"]),
        ({"shapes": ["lego-9x9"]}, ["shapes", "lego-4x2"]),
        ({"shapes": ["Pendulum-v1"]}, ["shapes", "gddpg tasks"]),
    ],
)
def test_bad_options_name_the_option(checkpoint, kwargs, words):
    with pytest.raises(ValueError) as e:
        adaptability_table(checkpoint, **{"episodes": 1, "offsets_mm": [], "clearances": [], "shapes": [], **kwargs})
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_needs_an_assembly_checkpoint(checkpoint):
    agent, scaling, info = load_agent(checkpoint)
    with pytest.raises(ValueError, match="assembly task"):
        adaptability_table((agent, scaling, {**info, "task": "Pendulum-v1"}), episodes=1)


def test_format_markdown_known_answer():
    rows = [
        AdaptRow(
            "reference", "ref", "lego-2x2", {}, 2, 0.5, 5.9876, -1.0, mean_time_to_seat_s=1.234, median_peak_force=20.06
        ),
        AdaptRow("offset", "offset radius 1 mm", "lego-2x2", {}, 2, 1.0, 6.0, -1.0),
    ]
    head = (
        "| condition | success rate | mean time to seat s | median peak force N | mean depth mm | episodes |\n"
        "|---|---|---|---|---|---|\n"
    )
    assert format_markdown(rows, "T") == (
        f"# T\n\n## Reference: the training condition\n\n{head}| ref | 0.500 | 1.23 | 20.1 | 5.988 | 2 |\n\n"
        f"## Unknown hole offset (radius of the disc the true hole moves in)\n\n"
        f"{head}| offset radius 1 mm | 1.000 | n/a | n/a | 6.000 | 2 |\n"
    )


def test_the_grid_runs_every_offset_at_every_clearance_and_draws_a_line_per_clearance(checkpoint):
    rows = adaptability_table(checkpoint, episodes=1, offsets_mm=[0, 2], clearances=[1e-4, 0.0], shapes=[], grid=True)
    assert [(r.study, r.env_options.get("hole_offset"), r.env_options.get("clearance")) for r in rows[1:]] == [
        ("grid", 0.0, 1e-4),
        ("grid", 0.002, 1e-4),
        ("grid", 0.0, 0.0),
        ("grid", 0.002, 0.0),
    ]
    assert all(r.median_peak_force is not None for r in rows)
    ax = plot_grid(rows)
    assert [line.get_label() for line in ax.get_lines()] == ["clearance 100 µm", "clearance 0"]
    np.testing.assert_allclose(ax.get_lines()[0].get_xdata(), [0.0, 2.0])


def test_the_spiral_baseline_runs_through_the_same_table():
    rows = adaptability_table(
        "spiral",
        episodes=2,
        offsets_mm=[0],
        clearances=[1e-4],
        shapes=[],
        grid=True,
        env_options={"action_mode": "cartesian", "horizon": 100},
    )
    assert [r.study for r in rows] == ["reference", "grid"]
    assert (
        rows[0].success_rate == 1.0 and 1.0 < rows[0].mean_time_to_seat_s < 4.0
    )  # it seats the brick from the nominal hole
    assert rows[0].mean_return == rows[1].mean_return  # the same condition, the same seeded episodes


def test_cli_writes_markdown(checkpoint, tmp_path, capsys):
    md = tmp_path / "out" / "adapt.md"
    argv = [
        "adapt",
        checkpoint,
        "--episodes",
        "1",
        "--offsets",
        "0,2",
        "--clearances",
        "1e-6",
        "--shapes",
        "lego-4x2-incomplete",
        "--out",
        str(md),
        "--no-progress",
        "--no-grid",
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    text = md.read_text(encoding="utf-8")
    assert printed == text + f"wrote {md}\n"
    assert text.startswith("# Adaptability of ddpg after 1 rollouts on lego-2x2")
    assert [
        line.split(" | ")[0] for line in text.splitlines() if line.startswith("| ") and "condition" not in line
    ] == [
        "| lego-2x2 (training: clearance 100 µm, offset radius 0 mm)",
        "| offset radius 0 mm",
        "| offset radius 2 mm",
        "| lego-4x2-incomplete",
        "| clearance 1 µm",
    ]


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--episodes", "0"], "--episodes must be an integer >= 1"),
        (["--offsets", "6,9"], "offsets: offset radius 9 mm"),
        (["--clearances", "1"], "clearances: clearance 1e+06 µm"),
    ],
)
def test_cli_errors(checkpoint, capsys, argv, message):
    assert main(["adapt", checkpoint, *argv, "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_cli_rejects_non_numbers(checkpoint, capsys):
    with pytest.raises(SystemExit) as e:  # argparse's own error, exit status 2
        main(["adapt", checkpoint, "--offsets", "1,a"])
    assert e.value.code == 2 and "--offsets must be comma-separated numbers" in capsys.readouterr().err


def test_cli_grid_writes_the_figure_next_to_the_table(checkpoint, tmp_path, capsys):
    md = tmp_path / "adapt.md"
    assert (
        main(
            [
                "adapt",
                checkpoint,
                "--episodes",
                "1",
                "--offsets",
                "0,1",
                "--clearances",
                "1e-4,0",
                "--shapes",
                "",
                "--out",
                str(md),
                "--no-progress",
            ]
        )
        == 0
    )
    assert md.with_suffix(".png").stat().st_size > 0
    rows = [line.split(" | ")[0] for line in md.read_text(encoding="utf-8").splitlines() if line.startswith("| offset")]
    assert rows == [
        "| offset radius 0 mm, clearance 100 µm",
        "| offset radius 1 mm, clearance 100 µm",
        "| offset radius 0 mm, clearance 0",
        "| offset radius 1 mm, clearance 0",
    ]
