"""Runs that cannot be corrupted silently: one test per case, each through `python -m gddpg` in a subprocess.

One writer per run directory (an OS lock), the log checked against its checkpoint on --resume (and --repair-log),
sweeps that check everything before the first run, named paths and causes for damaged files and full disks,
Gymnasium's contract on make_env, and one grammar for numbers.
"""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_bad_input import assert_error

from gddpg.cli import main
from gddpg.rl.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
# ddpg on lego-2x2 with 8-step episodes: a rollout takes milliseconds
FAST = [
    "--algo",
    "ddpg",
    "--task",
    "lego-2x2",
    "--env",
    "horizon=8",
    "--env",
    "torque_scale=0.01",
    "--seed",
    "3",
    "--eval-every",
    "2",
    "--eval-episodes",
    "1",
]
FAST += ["--hidden-sizes", "8x8", "--batch-size", "8", "--learning-starts", "20", "--no-progress"]


def gddpg(*argv, code=None, cwd=None, timeout=120):
    """``python -m gddpg ARGV`` (or ``python -c CODE ARGV``) in a subprocess: (exit status, stdout, stderr)."""
    cmd = [sys.executable, *(["-c", code] if code else ["-m", "gddpg"]), *map(str, argv)]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd or ROOT, env=ENV, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def in_process(argv, capsys):
    """``gddpg ARGV`` in this process (the case's subprocess test is beside it): (exit status, "", stderr)."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:  # argparse's own errors
        rc = e.code
    return rc, "", capsys.readouterr().err


def rows(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_time"} for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A straight 14-rollout run, and a 12-rollout run of the same seed (checkpoint at 12) to damage
    and resume to 14.
    """
    d = tmp_path_factory.mktemp("runs")
    assert main(["train", *FAST, "--rollouts", "14", "--out", str(d / "straight")]) == 0
    assert (
        main(
            [
                "train",
                *FAST,
                "--rollouts",
                "12",
                "--checkpoint-every",
                "4",
                "--keep-checkpoints",
                "--out",
                str(d / "base"),
            ]
        )
        == 0
    )
    return d


def damaged(runs, tmp_path, edit):
    """A copy of the 12-rollout run whose progress.csv lines (header first) ``edit`` rewrites (None: the file is
    deleted).
    """
    run = tmp_path / "run"
    shutil.copytree(runs / "base", run)
    log = run / "progress.csv"
    lines = log.read_bytes().splitlines(keepends=True)
    new = edit(lines)
    if new is None:
        log.unlink()
    else:
        log.write_bytes(b"".join(new))
    return run


def resume(run, *extra):
    return gddpg("train", "--algo", "ddpg", "--out", run, "--resume", "--rollouts", "14", "--no-progress", *extra)


# two `train` processes started at once on one --out: one runs, the other exits 2 naming its pid
def test_two_writers_on_one_directory(tmp_path):
    out = tmp_path / "run"
    cmd = lambda seed: [
        sys.executable,
        "-m",
        "gddpg",
        "train",
        *FAST,
        "--seed",
        str(seed),
        "--rollouts",
        "100000",
        "--checkpoint-every",
        "1",
        "--out",
        str(out),
    ]
    procs = [
        subprocess.Popen(cmd(seed), cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for seed in (3, 4)
    ]
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and all(p.poll() is None for p in procs):
            time.sleep(0.05)
        loser = next((p for p in procs if p.poll() is not None), None)
        assert loser is not None, "both processes are still writing the same directory"
        winner = procs[1 - procs.index(loser)]
        _, err = loser.communicate()
        assert loser.returncode == 2 and "Traceback" not in err, err
        assert f"is being written by another process (pid {winner.pid}" in err, err
        while not (out / "checkpoint.pt").exists() and winner.poll() is None:
            time.sleep(0.05)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            p.communicate(timeout=60)
    assert winner.returncode == 128 + signal.SIGTERM
    logged = [int(r["rollout"]) for r in rows(out / "progress.csv")]
    assert logged == list(range(1, len(logged) + 1))
    assert load_checkpoint(out)["train_config"]["seed"] == (3 if winner is procs[0] else 4)
    assert not (out / ".lock").exists()  # released, and removed, as the winner exited


# progress.csv truncated, then --resume --rollouts 14: refused, naming the file and the missing rows; --repair-log goes
# on
def test_truncated_log_is_refused_then_repaired(runs, tmp_path):
    run = damaged(runs, tmp_path, lambda lines: lines[:6] + [lines[6][:9]])  # rollouts 1-5 and part of 6
    before = (run / "progress.csv").read_bytes()
    assert_error(
        resume(run),
        2,
        f"{run / 'progress.csv'} does not match {run / 'checkpoint.pt'}",
        "the rows of rollouts 6-12 are missing",
        "--repair-log",
    )
    assert (run / "progress.csv").read_bytes() == before
    rc, out, err = resume(run, "--repair-log")
    assert rc == 0 and "Traceback" not in err, err
    assert "kept as" in err and (run / "progress.csv.damaged").read_bytes() == before
    assert rows(run / "progress.csv") == rows(runs / "straight" / "progress.csv")  # row for row a straight run's


# progress.csv deleted, then --resume: refused; --repair-log rewrites the whole history from the checkpoint
def test_deleted_log_is_refused_then_rewritten(runs, tmp_path):
    run = damaged(runs, tmp_path, lambda lines: None)
    assert_error(resume(run), 2, f"{run / 'progress.csv'} is missing", "records 12 rows of it")
    assert not (run / "progress.csv").exists()
    rc, _, err = resume(run, "--repair-log")
    assert rc == 0, err
    assert rows(run / "progress.csv") == rows(runs / "straight" / "progress.csv")


# a row duplicated (in the middle, or the last one again at the end), then --resume: refused
@pytest.mark.parametrize(
    ("where", "phrase"),
    [
        (3, "the row of rollout 3 appears twice (lines 4 and 5): a duplicated row"),
        (12, "row 13, after the 12 rows the checkpoint records, is rollout 12, not rollout 13"),
    ],
)
def test_duplicated_row_is_refused(runs, tmp_path, capsys, where, phrase):
    run = damaged(runs, tmp_path, lambda lines: lines[: where + 1] + [lines[where]] + lines[where + 1 :])
    argv = ["train", "--algo", "ddpg", "--out", run, "--resume", "--rollouts", "14", "--no-progress"]
    assert_error(
        resume(run) if where == 3 else in_process(argv, capsys),
        2,
        f"{run / 'progress.csv'} does not match {run / 'checkpoint.pt'}: {phrase}",
    )


def test_changed_row_is_refused(runs, tmp_path):
    def edit(lines):
        fields = lines[4].split(b",")
        fields[3] = b"-0.001"  # rollout 4's return
        return lines[:4] + [b",".join(fields)] + lines[5:]

    run = damaged(runs, tmp_path, edit)
    assert_error(
        resume(run),
        2,
        f"{run / 'progress.csv'} does not match",
        "the row of rollout 4 differs from the checkpoint's copy (column return)",
    )


def test_rows_a_kill_left_past_the_checkpoint_are_cut_off(runs, tmp_path):
    """A run killed after logging rollouts 9-12 (the last cut short) but before its next checkpoint, at 8: those rows
    go, as they always did.
    """
    run = tmp_path / "run"
    shutil.copytree(runs / "base", run)
    shutil.copy(run / "checkpoint_000008.pt", run / "checkpoint.pt")
    with open(run / "progress.csv", "ab") as f:
        f.write(b"13,10")
    rc, _, err = resume(run)
    assert rc == 0, err
    assert rows(run / "progress.csv") == rows(runs / "straight" / "progress.csv")


# --out "": refused, nothing written into the current directory
def test_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    assert_error(gddpg("train", *FAST, "--rollouts", "1", "--out", "", cwd=tmp_path), 2, "--out", "empty")
    monkeypatch.chdir(tmp_path)
    assert_error(in_process(["sweep", "--algos", "ddpg", "--rollouts", "1", "--out", ""], capsys), 2, "--out", "empty")
    assert list(tmp_path.iterdir()) == []


# sweep overrides go through train's checks before any worker starts
@pytest.mark.parametrize(
    ("entry", "phrase"),
    [
        ("ddpg:noise_sigma=abc", "noise_sigma must be a float; got 'abc'"),
        ("ddpg:noise_sigma=-1", "noise_sigma must be a number in [0, 10]"),
        ("guided-ddpg:c=nan", "c must be"),
    ],
)
def test_sweep_overrides_are_checked_before_any_run(tmp_path, capsys, entry, phrase):
    argv = ["sweep", "--algos", entry, "--rollouts", "1", "--out", tmp_path / "sw"]
    assert_error(
        gddpg(*argv) if entry.endswith("abc") else in_process(argv, capsys), 2, f"--algos entry {entry!r}", phrase
    )
    assert not (tmp_path / "sw").exists()


# a grid of 10^8 runs: refused at once with its size
def test_sweep_grid_size_is_limited(tmp_path):
    assert_error(
        gddpg(
            "sweep",
            "--algos",
            "ddpg,td3",
            "--seeds",
            "0-100000000",
            "--rollouts",
            "1",
            "--out",
            tmp_path / "sw",
            timeout=60,
        ),
        2,
        "would start 200000002 runs",
        "--max-runs 1000",
    )
    assert not (tmp_path / "sw").exists()


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_sweep_workers_at_least_one(tmp_path, capsys, workers):
    argv = ["sweep", "--algos", "ddpg", "--workers", workers, "--rollouts", "1", "--out", tmp_path / "sw"]
    assert_error(gddpg(*argv) if workers == "0" else in_process(argv, capsys), 2, "--workers must be an integer >= 1")
    assert not (tmp_path / "sw").exists()


# sweep --out a file, or a train run's directory
def test_sweep_out_file_or_run_directory_is_refused(runs, tmp_path):
    (tmp_path / "file").write_text("x")
    assert_error(
        gddpg("sweep", "--algos", "ddpg", "--rollouts", "1", "--out", tmp_path / "file"),
        2,
        f"--out must be a directory (new, or a sweep's); '{tmp_path / 'file'}' is a file",
    )
    run = tmp_path / "run"
    shutil.copytree(runs / "base", run)
    before = sorted(p.name for p in run.iterdir())
    assert_error(
        gddpg("sweep", "--algos", "ddpg", "--rollouts", "1", "--out", run),
        2,
        f"--out '{run}' holds a run of `gddpg train`",
    )
    assert sorted(p.name for p in run.iterdir()) == before


# a full disk while a checkpoint is written: ENOSPC and the path named, exit 1, the previous checkpoint kept
DISK_FULL = """
import builtins, errno, sys
real_open, opened = builtins.open, []
class Full:
    def __init__(self, f): self.f, self.written = f, 0
    def write(self, b):
        self.written += len(b)
        if self.written > 4096: raise OSError(errno.ENOSPC, "No space left on device")
        return self.f.write(b)
    def __getattr__(self, name): return getattr(self.f, name)
    def __enter__(self): return self
    def __exit__(self, *a): self.f.close()
def full_open(file, mode="r", *args, **kwargs):
    f = real_open(file, mode, *args, **kwargs)
    if ".checkpoint.pt." in str(file):
        opened.append(file)
        if len(opened) == 2:  # the second checkpoint: the disk is full now
            return Full(f)
    return f
builtins.open = full_open
from gddpg.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_disk_full_names_the_cause_and_keeps_the_checkpoint(tmp_path):
    out = tmp_path / "run"
    rc, _, err = gddpg("train", *FAST, "--rollouts", "4", "--checkpoint-every", "2", "--out", out, code=DISK_FULL)
    assert rc == 1 and "Traceback" not in err, err
    assert (
        f"cannot write {out / 'checkpoint.pt'}: No space left on device (ENOSPC); "
        "the previous checkpoint.pt there is kept" in err
    ), err
    assert load_checkpoint(out)["counters"]["rollout"] == 2
    assert not list(out.glob("*.tmp"))
    rc, _, err = gddpg(
        "train", "--algo", "ddpg", "--out", out, "--resume", "--no-progress"
    )  # the rows past rollout 2 are cut off
    assert rc == 0, err
    assert [r["rollout"] for r in rows(out / "progress.csv")] == ["1", "2", "3", "4"]


# garbled or header-only progress.csv given to train --resume or plot: the file is named
def test_garbled_or_header_only_log_names_the_file(runs, tmp_path, capsys):
    garbled = damaged(runs, tmp_path, lambda lines: lines[:3] + [b"\xa3\xff" + lines[3]] + lines[4:])
    assert_error(resume(garbled), 2, f"{garbled / 'progress.csv'} is damaged or not a gddpg log: byte 0xa3 at offset")
    header_only = tmp_path / "h"
    shutil.copytree(runs / "base", header_only)
    (header_only / "progress.csv").write_bytes((header_only / "progress.csv").read_bytes().splitlines(keepends=True)[0])
    argv = ["train", "--algo", "ddpg", "--out", header_only, "--resume", "--rollouts", "14", "--no-progress"]
    assert_error(
        in_process(argv, capsys),
        2,
        f"{header_only / 'progress.csv'} does not match",
        "rows of rollouts 1-12 are missing",
    )
    sweep = tmp_path / "sweep"
    for name, source in (("garbled", garbled), ("header", header_only)):
        d = sweep / name / "ddpg" / "seed0"
        d.mkdir(parents=True)
        shutil.copy(source / "progress.csv", d / "progress.csv")
    assert_error(
        gddpg("plot", sweep / "garbled", "--figure", "fig6b"),
        2,
        f"{sweep / 'garbled' / 'ddpg' / 'seed0' / 'progress.csv'} is damaged",
    )
    assert_error(
        in_process(["plot", sweep / "header", "--figure", "table1"], capsys),
        2,
        f"{sweep / 'header' / 'ddpg' / 'seed0' / 'progress.csv'} holds only its header",
    )


# SIGKILL while best.pt (or a checkpoint) is written: the next start removes the orphaned temporary file
KILLED_IN_WRITE = """
import os, signal, sys
real_fsync, name, nth, seen = os.fsync, os.environ["KILL_IN"], int(os.environ["KILL_AT"]), []
def fsync(fd):
    if f".{name}." in os.readlink(f"/proc/self/fd/{fd}"):
        seen.append(fd)
        if len(seen) == nth:  # the file is written, not yet renamed into place
            os.kill(os.getpid(), signal.SIGKILL)
    return real_fsync(fd)
os.fsync = fsync
from gddpg.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize(("name", "nth", "again"), [("best.pt", 1, []), ("checkpoint.pt", 2, ["--resume"])])
def test_orphaned_temporary_file_is_removed_on_the_next_start(tmp_path, name, nth, again):
    out = tmp_path / "run"
    argv = ["train", *FAST, "--rollouts", "4", "--eval-every", "1", "--checkpoint-every", "1", "--out", out]
    cmd = [sys.executable, "-c", KILLED_IN_WRITE, *map(str, argv)]
    p = subprocess.run(
        cmd, capture_output=True, text=True, cwd=ROOT, env={**ENV, "KILL_IN": name, "KILL_AT": str(nth)}, timeout=120
    )
    assert p.returncode == -signal.SIGKILL, p.stderr
    orphans = list(out.glob(f".{name}.*.tmp"))
    assert len(orphans) == 1
    rc, _, err = gddpg(*(argv if not again else ["train", "--algo", "ddpg", "--out", out, *again, "--no-progress"]))
    assert rc == 0, err
    assert not list(out.glob(".*.tmp"))
    assert [r["rollout"] for r in rows(out / "progress.csv")] == ["1", "2", "3", "4"]


# Gymnasium's contract on make_env's env, and gymnasium.make's ValueError
ENV_CONTRACT = """
import gymnasium as gym, numpy as np
import gddpg
from gddpg import make_env
def outcome(f):
    try:
        f()
        return "ok"
    except Exception as e:
        return type(e).__name__
env = make_env("lego-2x2", horizon=3)
print("step before reset", outcome(lambda: env.step(np.zeros(6))))
env.reset(seed=0)
print("step (6,)", outcome(lambda: env.step(np.zeros(6))))
print("step (6, 1)", outcome(lambda: env.step(np.zeros((6, 1)))))
print("step (1, 6)", outcome(lambda: env.step(np.zeros((1, 6)))))
print("reset unknown option", outcome(lambda: env.reset(seed=0, options={"clearance": 1e-5})))
env.close()
print("step after close", outcome(lambda: env.step(np.zeros(6))))
print("make bogus", outcome(lambda: gym.make("gddpg/LegoInsertion-v0", bogus=1)))
print("make step before reset", outcome(lambda: gym.make("gddpg/LegoInsertion-v0").step(np.zeros(6))))
"""


def test_env_keeps_gymnasiums_contract():
    rc, out, err = gddpg(code=ENV_CONTRACT)
    assert rc == 0, err
    assert out.splitlines() == [
        "step before reset ResetNeeded",
        "step (6,) ok",
        "step (6, 1) ValueError",
        "step (1, 6) ValueError",
        "reset unknown option ValueError",
        "step after close ClosedEnvironmentError",
        "make bogus ValueError",
        "make step before reset ResetNeeded",
    ]


# one grammar for numbers: --rollouts 2e0 as a config int is read, 1.5 is not an integer; --hidden-sizes -5x3 reaches
# its check
def test_one_grammar_for_numbers(tmp_path, capsys):
    rc, out, err = gddpg("train", *FAST, "--rollouts", "2e0", "--env", "horizon=4e0", "--out", tmp_path / "run")
    assert rc == 0, err
    assert [r["rollout"] for r in rows(tmp_path / "run" / "progress.csv")] == ["1", "2"] and load_checkpoint(
        tmp_path / "run"
    )["env_options"]["horizon"] == 4
    assert_error(
        gddpg("train", *FAST, "--rollouts", "1", "--hidden-sizes", "-5x3", "--out", tmp_path / "x"),
        2,
        "hidden_sizes must be a non-empty tuple of integers in [1, 65536]; got (-5, 3)",
    )
    for argv in (
        ["train", *FAST, "--rollouts", "1.5", "--out", str(tmp_path / "x")],
        ["sweep", "--algos", "ddpg", "--rollouts", "1e-3", "--out", str(tmp_path / "sw")],
    ):
        with pytest.raises(SystemExit) as exit_info:  # argparse's error, as the subprocess above would print it
            main(argv)
        assert exit_info.value.code == 2
        assert (
            f"argument --rollouts: invalid int value: '{argv[argv.index('--rollouts') + 1]}'" in capsys.readouterr().err
        )
    assert not (tmp_path / "x").exists() and not (tmp_path / "sw").exists()


# no traceback for bad input on any command
@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--algo", "ddpg", "--rollouts", "1", "--batch-size", "-1e3", "--out", "{tmp}/t"],
        ["evaluate", "{tmp}/none", "--episodes", "2"],
        ["sweep", "--algos", "td3:policy_noise=x", "--rollouts", "1", "--out", "{tmp}/s"],
        ["plot", "{tmp}/none", "--figure", "fig5"],
        ["adapt", "spiral", "--episodes", "0"],
        ["replay", "{tmp}/none"],
        ["bench", "env", "--episodes", "1.5"],
        ["demo", "--rollouts", "1e-1", "--out", "{tmp}/d"],
    ],
)
def test_bad_input_on_any_command_is_one_line(argv, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse's own errors
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and err.strip(), (argv, err)


# sweep and adapt take the lock too: a directory (or a table file) held by another process is refused, naming its pid
HOLDER = """
import sys, time
from gddpg.rundir import hold
with hold(sys.argv[1], file=sys.argv[2] or None):
    print("held", flush=True)
    time.sleep(120)
"""


@pytest.mark.parametrize(
    ("file", "argv"),
    [
        ("", ["sweep", "--algos", "ddpg", "--rollouts", "1", "--out", "{d}"]),
        ("t.md", ["adapt", "spiral", "--episodes", "1", "--out", "{d}/t.md"]),
    ],
)
def test_sweep_and_adapt_refuse_a_held_output(tmp_path, file, argv):
    d = tmp_path / "out"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(d), file], cwd=ROOT, env=ENV, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        assert_error(
            gddpg(*[a.replace("{d}", str(d)) for a in argv]),
            2,
            f"is being written by another process (pid {holder.pid}",
        )
    finally:
        holder.kill()
        holder.wait()
    assert not (d / "sweep.json").exists() and not (d / "t.md").exists()


def test_integer_grammar():
    from gddpg.options import parse_field, parse_int, parse_value

    assert [parse_int(t) for t in ("1000", "1_000", "1e6", "2.0", " 3 ", "-1e3")] == [1000, 1000, 1000000, 2, 3, -1000]
    for bad in ("1.5", "1e-3", "abc", "inf", "nan", "1e999999999", ""):
        with pytest.raises(ValueError, match="integer"):
            parse_int(bad)
    assert parse_field(int, "1e6") == 1000000 and parse_field(tuple[int, ...], "400x300") == (400, 300)
    assert [parse_value(t) for t in ("1e3", "1e-4", "2.5", "7", "x")] == [1000, 1e-4, 2.5, 7, "x"] and type(
        parse_value("1e3")
    ) is int
