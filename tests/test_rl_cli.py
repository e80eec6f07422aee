"""``python -m gddpg train`` / ``evaluate``: CSV columns, eval rows, resume, evaluate output, bad options."""

import csv

import pytest

from gddpg.cli import main

COMMON = [
    "--hidden-sizes",
    "16,16",
    "--batch-size",
    "16",
    "--learning-starts",
    "50",
    "--eval-episodes",
    "1",
    "--no-progress",
]


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_train_writes_csv_and_evaluate_prints(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(
        [
            "train",
            "--algo",
            "td3",
            "--task",
            "lego-2x2",
            "--env",
            "action_mode=cartesian",
            "--env",
            "horizon=10",
            "--seed",
            "2",
            "--rollouts",
            "4",
            "--eval-every",
            "2",
            "--out",
            str(out),
            *COMMON,
            "--policy-delay",
            "3",
        ]
    )
    assert rc == 0
    rows = _rows(out / "progress.csv")
    for col in (
        "rollout",
        "env_steps",
        "return",
        "success",
        "wall_time",
        "eval_return",
        "eval_success",
        "critic_loss",
        "actor_loss",
    ):
        assert col in rows[0], col
    assert [r["rollout"] for r in rows] == ["1", "2", "3", "4"]
    assert [r["env_steps"] for r in rows] == ["10", "20", "30", "40"]
    assert [r["eval_return"] != "" for r in rows] == [False, True, False, True]
    assert [r["eval_success"] != "" for r in rows] == [False, True, False, True]
    assert all(float(r["wall_time"]) > 0 for r in rows)
    capsys.readouterr()

    # Resume continues the same run to more rollouts.
    assert main(["train", "--algo", "td3", "--out", str(out), "--resume", "--rollouts", "5", "--no-progress"]) == 0
    assert [r["rollout"] for r in _rows(out / "progress.csv")] == ["1", "2", "3", "4", "5"]
    capsys.readouterr()

    assert main(["evaluate", str(out), "--episodes", "2"]) == 0
    text = capsys.readouterr().out
    mean = float(next(line for line in text.splitlines() if line.startswith("mean_return")).split()[1])
    rate = float(next(line for line in text.splitlines() if line.startswith("success_rate")).split()[1])
    assert -10.0 < mean < 0.0 and 0.0 <= rate <= 1.0


def test_evaluate_matches_trainer_eval(tmp_path, capsys):
    out = tmp_path / "p"
    assert (
        main(
            [
                "train",
                "--algo",
                "sac",
                "--task",
                "Pendulum-v1",
                "--rollouts",
                "1",
                "--out",
                str(out),
                *COMMON,
                "--reward-scale",
                "10",
            ]
        )
        == 0
    )
    last = _rows(out / "progress.csv")[-1]
    capsys.readouterr()
    assert main(["evaluate", str(out / "checkpoint.pt"), "--task", "Pendulum-v1", "--episodes", "1"]) == 0
    text = capsys.readouterr().out
    assert f"mean_return {float(last['eval_return']):.6g}" in text
    assert "success_rate n/a" in text


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--algo", "ddpg", "--reward-scale", "10"], "algo ddpg has no option --reward-scale"),
        (["--algo", "ddpg", "--tau", "2"], r"tau must be a number in \(0, 1\]"),
        (["--algo", "sac", "--env", "action_mode"], "--env must be KEY=VALUE"),
        (["--algo", "ddpg", "--env", "action_mode=joint"], "action_mode must be one of torque, cartesian"),
        (["--algo", "ddpg", "--task", "NoSuchTask-v9"], "task must be one of"),
        (["--algo", "ddpg", "--eval-episodes", "0"], r"eval_episodes must be an integer in \[1"),
    ],
)
def test_bad_options_exit_2_naming_the_option(argv, message, tmp_path, capsys):
    assert main(["train", *argv, "--out", str(tmp_path / "x"), "--rollouts", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert __import__("re").search(message, err), err


def test_best_checkpoint_follows_the_best_evaluation(tmp_path):
    from gddpg.algorithms import make_trainer
    from gddpg.rl import DDPGConfig, TrainConfig
    from gddpg.rl.checkpoint import load_checkpoint

    train = TrainConfig(rollouts=4, eval_every=1, eval_episodes=1, checkpoint_every=0, progress=False)
    trainer = make_trainer(
        "ddpg", "Pendulum-v1", DDPGConfig(hidden_sizes=(16, 16), learning_starts=50), train, None, tmp_path
    )
    rows = trainer.train()
    best_row = max(rows, key=lambda r: r["eval_return"])  # Pendulum reports no success: ranked by return
    state = load_checkpoint(tmp_path / "best.pt")
    assert state["counters"]["rollout"] == best_row["rollout"]
    assert trainer.best == (float("-inf"), best_row["eval_return"])


def test_init_from_starts_a_new_run_with_the_sources_config_and_the_given_env(tmp_path, capsys):
    """A curriculum's next stage: the source's config (network sizes included) with the flags applied, the env as --env
    says, a fresh log.
    """
    from gddpg.rl.checkpoint import load_checkpoint

    src, nxt = tmp_path / "src", tmp_path / "next"
    assert (
        main(
            [
                "train",
                "--algo",
                "ddpg",
                "--task",
                "lego-2x2",
                "--env",
                "horizon=10",
                "--rollouts",
                "2",
                "--eval-every",
                "0",
                "--out",
                str(src),
                *COMMON,
            ]
        )
        == 0
    )
    argv = [
        "train",
        "--algo",
        "ddpg",
        "--task",
        "lego-2x2",
        "--env",
        "horizon=12",
        "--env",
        "clearance=5e-5",
        "--rollouts",
        "1",
        "--out",
        str(nxt),
        "--noise-sigma",
        "0.05",
        "--no-progress",
    ]
    assert main([*argv, "--init-from", str(src)]) == 0
    state, source = load_checkpoint(nxt), load_checkpoint(src)
    assert state["config"] == {
        **source["config"],
        "noise_sigma": 0.05,
    }  # hidden sizes 16x16 and the rest from the source
    assert state["env_options"] == {"horizon": 12, "clearance": 5e-5} and state["init_from"] == str(src)
    assert [r["env_steps"] for r in _rows(nxt / "progress.csv")] == ["12"]
    capsys.readouterr()
    assert (
        main(["train", "--algo", "td3", "--out", str(tmp_path / "x"), "--rollouts", "1", "--init-from", str(src)]) == 2
    )
    assert "is a ddpg run; this run's algo is 'td3'" in capsys.readouterr().err
    assert (
        main(["train", "--algo", "ddpg", "--out", str(nxt), "--resume", "--rollouts", "3", "--init-from", str(src)])
        == 2
    )
    assert "give one of them" in capsys.readouterr().err
    assert main(["train", "--algo", "ddpg", "--out", str(tmp_path / "y"), "--rollouts", "1", "--keep-replay"]) == 2
    assert "give --init-from too" in capsys.readouterr().err
