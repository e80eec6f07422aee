"""Issue 15's table, one test per row: bad input exits 2 (a failed run 1) with one line naming the option or file, no
traceback.
"""

import io
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gddpg import make_env
from gddpg.cli import main
from gddpg.rl.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[1]
TINY = [
    "--hidden-sizes",
    "8,8",
    "--batch-size",
    "8",
    "--learning-starts",
    "50",
    "--eval-episodes",
    "1",
    "--no-progress",
]
NO_MESHCAT = "import sys; sys.modules['meshcat'] = None; from gddpg.cli import main; sys.exit(main(sys.argv[1:]))"


def gddpg(*argv, code=None, cwd=None):
    """Run ``python -m gddpg ARGV`` (or ``python -c CODE ARGV``) in a subprocess: (exit status, stdout, stderr)."""
    cmd = [sys.executable, *(["-c", code] if code else ["-m", "gddpg"]), *map(str, argv)]
    p = subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
        timeout=120,
    )
    return p.returncode, p.stdout, p.stderr


def assert_error(result, status, *phrases):
    rc, out, err = result
    assert rc == status, (rc, out, err)
    assert "Traceback" not in err + out, err
    for phrase in phrases:
        assert phrase in err, (phrase, err)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A finished 1-rollout DDPG run on Pendulum-v1."""
    out = tmp_path_factory.mktemp("runs") / "ddpg"
    assert main(["train", "--algo", "ddpg", "--task", "Pendulum-v1", "--rollouts", "1", "--out", str(out), *TINY]) == 0
    return out


@pytest.fixture(scope="module")
def broken(run_dir, tmp_path_factory):
    """Checkpoint files as a kill, a full disk or a bad copy leaves them: truncated, empty, text, flipped bytes."""
    d, data = tmp_path_factory.mktemp("broken"), (run_dir / "checkpoint.pt").read_bytes()
    with zipfile.ZipFile(io.BytesIO(data)) as z:  # flip bytes inside the largest record's data, not in a header
        info = max(z.infolist(), key=lambda i: i.file_size)
    middle = (
        info.header_offset + 30 + len(info.filename.encode()) + 64 + info.file_size // 2
    )  # local header: 30 bytes, name, <= 64 bytes of padding
    flipped = bytearray(data)
    for i in range(middle, middle + 64):
        flipped[i] ^= 0xA5
    files = {
        "truncated": data[: len(data) // 2],
        "empty": b"",
        "text": b"step,return\n1,-3.2\n",
        "flipped": bytes(flipped),
    }
    for name, content in files.items():
        (d / name).mkdir()
        (d / name / "checkpoint.pt").write_bytes(content)
    return d


# row 1: an env option the task does not have
def test_unknown_env_option_names_it_and_the_options(run_dir, tmp_path, capsys):
    assert_error(
        gddpg("train", "--algo", "ddpg", "--env", "foo=1", "--rollouts", "2", "--out", tmp_path / "X"),
        2,
        "env option foo is not an option of task 'lego-2x2'",
        "torque_scale",
    )
    assert not (tmp_path / "X").exists()
    assert (
        main(
            [
                "train",
                "--algo",
                "ddpg",
                "--task",
                "Pendulum-v1",
                "--env",
                "clearance=1e-4",
                "--rollouts",
                "2",
                "--out",
                str(tmp_path / "Y"),
            ]
        )
        == 2
    )
    assert "env option clearance is not an option of task 'Pendulum-v1'; its options are" in capsys.readouterr().err
    assert main(["evaluate", str(run_dir), "--env", "foo=1"]) == 2
    assert "env option foo is not an option of task 'Pendulum-v1'" in capsys.readouterr().err


# row 2: truncated, empty or text checkpoints, for each command that reads one
def test_unreadable_checkpoints_name_the_file(broken, capsys):
    assert_error(
        gddpg("evaluate", broken / "truncated"),
        2,
        f"checkpoint '{broken / 'truncated' / 'checkpoint.pt'}' cannot be read",
        "truncated, corrupted or not a checkpoint",
    )
    assert_error(
        gddpg("train", "--algo", "ddpg", "--out", broken / "empty", "--resume"),
        2,
        f"checkpoint '{broken / 'empty' / 'checkpoint.pt'}' is empty (0 bytes)",
    )
    for argv in (
        ["replay", str(broken / "text")],
        ["adapt", str(broken / "text")],
        ["evaluate", str(broken / "empty" / "checkpoint.pt")],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "checkpoint '" in err and str(broken) in err and "not a" in err, (argv, err)


# row 3: flipped bytes
def test_flipped_bytes_name_the_file(broken):
    assert_error(
        gddpg("evaluate", broken / "flipped"),
        2,
        f"checkpoint '{broken / 'flipped' / 'checkpoint.pt'}' cannot be read",
        "fails its CRC check",
    )


# row 4: evaluate --task keeps the checkpoint's other env options (torque_scale=0.01)
def test_evaluate_on_another_task_keeps_the_checkpoint_env_options(capsys):
    policy = ROOT / "results" / "lego-2x2-gentle" / "adapt_policy.pt"
    assert load_checkpoint(policy)["env_options"]["torque_scale"] == 0.01
    rc, out, err = gddpg("evaluate", policy, "--task", "lego-4x2", "--episodes", "1")
    assert rc == 0 and "Traceback" not in err, err
    assert "torque_scale=0.01" in out and "success_rate 1.000" in out, out  # at full torque it is 0.000
    assert main(["evaluate", str(policy), "--task", "lego-4x2", "--episodes", "1", "--env", "horizon=3"]) == 0
    assert "horizon=3" in (text := capsys.readouterr().out) and "torque_scale=0.01" in text


# row 5: --out already holding a run
def test_out_holding_a_run_is_not_overwritten(run_dir, tmp_path, capsys):
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    result = gddpg("train", "--algo", "td3", "--task", "Pendulum-v1", "--rollouts", "2", "--out", run_dir)
    assert_error(
        result,
        2,
        f"--out '{run_dir}' already holds a ddpg run on Pendulum-v1 at rollout 1 of 1",
        "--algo ddpg --resume",
        "new --out directory",
        "--overwrite",
    )
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before
    other = tmp_path / "other"
    other.mkdir()
    for name, data in before.items():
        (other / name).write_bytes(data)
    assert (
        main(
            [
                "train",
                "--algo",
                "td3",
                "--task",
                "Pendulum-v1",
                "--rollouts",
                "1",
                "--out",
                str(other),
                "--overwrite",
                *TINY,
            ]
        )
        == 0
    )
    assert load_checkpoint(other)["algo"] == "td3"


# rows 6 and 7 (SIGTERM, Ctrl-C mid-rollout, resume): tests/test_interrupt.py


# row 8: --rollouts 0, and --resume with nothing to do
def test_zero_rollouts_and_nothing_to_resume(run_dir, tmp_path, capsys):
    assert_error(
        gddpg("train", "--algo", "ddpg", "--rollouts", "0", "--out", tmp_path / "X"),
        2,
        "--rollouts must be an integer >= 1",
    )
    assert not (tmp_path / "X").exists()
    assert main(["train", "--algo", "ddpg", "--out", str(run_dir), "--resume", "--rollouts", "1"]) == 2
    err = capsys.readouterr().err
    assert (
        "already has 1 rollouts, which reaches --rollouts 1: nothing to train; "
        "give a larger --rollouts (e.g. --rollouts 2)" in err
    )


# row 9: booleans are booleans
def test_boolean_options_accept_only_booleans(capsys, tmp_path):
    from gddpg.options import parse_env_options

    for name in ("gravity_compensation", "terminate_on_success", "substep_diagnostics"):
        for bad in ("no", "maybe", 1, 0.0, None):
            with pytest.raises(ValueError, match=f"{name} must be True or False; got {bad!r}"):
                make_env("lego-2x2", **{name: bad})
    assert make_env("lego-2x2", gravity_compensation=np.bool_(False)).unwrapped.model.body_gravcomp.sum() == 0.0
    assert parse_env_options(["gravity_compensation=0", "terminate_on_success=true", "horizon=1"]) == {
        "gravity_compensation": False,
        "terminate_on_success": True,
        "horizon": 1,
    }
    assert (
        main(
            [
                "train",
                "--algo",
                "ddpg",
                "--env",
                "gravity_compensation=no",
                "--rollouts",
                "1",
                "--out",
                str(tmp_path / "X"),
            ]
        )
        == 2
    )
    assert "gravity_compensation must be True or False; got 'no'" in capsys.readouterr().err


# a range env option from the command line: numbers separated by commas become a tuple the env accepts
def test_range_env_option_parses_to_a_tuple(capsys, tmp_path):
    from gddpg.options import parse_env_options

    opts = parse_env_options(["clearance_range=0,1e-4", "action_mode=torque"])
    assert opts == {"clearance_range": (0.0, 1e-4), "action_mode": "torque"}
    env = make_env("lego-2x2", **opts).unwrapped
    drawn = []
    for seed in range(5):
        env.reset(seed=seed)
        drawn.append(env.clearance)
    assert all(0.0 <= c <= 1e-4 for c in drawn) and len(set(drawn)) == 5
    assert parse_env_options(["clearance_range=0,x"]) == {
        "clearance_range": "0,x"
    }  # not numbers: left for the env to reject
    assert (
        main(
            ["train", "--algo", "ddpg", "--env", "clearance_range=0,x", "--rollouts", "1", "--out", str(tmp_path / "X")]
        )
        == 2
    )
    assert "clearance_range must be None or (low, high) in [0, 0.002] m; got '0,x'" in capsys.readouterr().err


# row 10: every option's type checked; numpy scalars are numbers
def test_option_types_are_checked_and_numpy_scalars_accepted():
    with pytest.raises(ValueError, match="contact must be None .* or a gddpg.sim.tasks.ContactParams; got 'x'"):
        make_env("lego-2x2", contact="x")
    with pytest.raises(ValueError, match="action_mode must be one of torque, cartesian; got 3"):
        make_env("lego-2x2", action_mode=3)
    with pytest.raises(ValueError, match=r"clearance must be a number in \[0, 0.002\] m; got True"):
        make_env("lego-2x2", clearance=True)
    env = make_env("lego-2x2", clearance=np.float32(2e-4), horizon=np.int64(7), torque_scale=np.float64(0.5)).unwrapped
    assert env.horizon == 7 and env.torque_scale == 0.5 and abs(env.clearance - 2e-4) < 1e-10


# row 11: bench --help
def test_bench_help_prints():
    rc, out, err = gddpg("bench", "--help")
    assert (
        rc == 0
        and "Traceback" not in err
        and "learning: rollouts and minutes until" in " ".join(out.split())
        and "90%" in out
    ), err


# row 12: replay and demo --live on without meshcat
def test_meshcat_missing_is_a_message(run_dir, tmp_path):
    assert_error(gddpg("replay", run_dir, code=NO_MESHCAT), 2, "replay needs the meshcat package", "pip install")
    assert_error(
        gddpg("demo", "--live", "on", "--out", tmp_path / "demo", code=NO_MESHCAT),
        2,
        "--live on needs the meshcat package",
    )
    assert not (tmp_path / "demo").exists()  # before any training


# row 13 (Q^to overflow) belongs to the guided-DDPG change of issue 12.


def test_debug_shows_the_traceback(broken):
    rc, _, err = gddpg("evaluate", broken / "text", "--debug")
    assert rc == 1 and "Traceback" in err and "ValueError: checkpoint" in err


def test_an_optional_config_flag_names_its_values_and_takes_none(capsys, tmp_path):
    assert (
        main(["train", "--algo", "ddpg", "--return-upper-bound", "x", "--rollouts", "1", "--out", str(tmp_path / "X")])
        == 2
    )
    assert "return_upper_bound must be a number, none or 'env'; got 'x'" in capsys.readouterr().err
    assert (
        main(
            [
                "train",
                "--algo",
                "ddpg",
                "--return-upper-bound",
                "none",
                "--env",
                "horizon=2",
                "--rollouts",
                "1",
                "--out",
                str(tmp_path / "Y"),
            ]
        )
        == 0
    )


def test_bench_epoch_names_a_bad_mode_before_loading_anything(tmp_path):
    rc, out, err = gddpg("bench", "epoch", tmp_path / "none.pt", "--modes", "linear,control_limited=maybe")
    assert rc == 2 and "Traceback" not in err and "control_limited" in err and "bool" in err, err
    rc, out, err = gddpg("bench", "epoch", tmp_path / "none.pt", "--modes", "fast")
    assert rc == 2 and "--modes entry 'fast'" in err, err
