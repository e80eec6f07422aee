"""SIGINT / SIGTERM at a random moment: the checkpoint rolls back to the last rollout, and --resume continues
bit-identically.
"""

import csv
import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from gddpg.algorithms import get_algorithm, make_trainer, resume
from gddpg.rl import TrainConfig, load_checkpoint
from gddpg.rl.checkpoint import atomic_save
from gddpg.rl.interrupts import Interrupted

TINY = dict(hidden_sizes=(16, 16), batch_size=16, learning_starts=50)
GUIDED = dict(
    hidden_sizes=(16, 16),
    batch_size=16,
    supervision_batch=16,
    trajopt_samples=2,
    n_trajopt=1,
    n_ddpg=2,
    n_inc=1,
    epochs=2,
)
GUIDED_ENV = {"horizon": 8, "torque_scale": 0.01}


@pytest.fixture(autouse=True)
def _sigint_not_ignored():
    """Ctrl-C as a terminal delivers it: a shell that starts the tests in the background (``cmd &``) hands them
    SIGINT ignored, and the trainer rightly leaves an ignored signal alone (a sweep's workers rely on that)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _rows(path):
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_time"} for r in csv.DictReader(f)]


def assert_same(a, b, where="state"):
    """Every tensor, array and number of two checkpoint states equal (bitwise)."""
    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b), where
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            if k not in ("wall_time", "interrupted"):
                assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.random.Generator):
        assert_same(a.bit_generator.state, b.bit_generator.state, where)
    elif dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert_same(vars(a), vars(b), where)
    elif hasattr(a, "__dict__") and not callable(a):
        assert_same(vars(a), vars(b), where)
    else:
        assert a == b or (a != a and b != b), (where, a, b)


def _signal_at(trainer, n, signum):
    """Make the ``n``-th env step (training or evaluation env) send ``signum`` to this process."""
    calls = [0]

    def wrap(env):
        step = env.step

        def stepping(action):
            calls[0] += 1
            if calls[0] == n:
                os.kill(os.getpid(), signum)  # delivered at some bytecode soon after: anywhere in the loop
            return step(action)

        env.step = stepping

    wrap(trainer.env)
    wrap(trainer.eval_env)
    return calls


def _interrupted_then_resumed(build, out, n, signum):
    tr = build(out)
    _signal_at(tr, n, signum)
    with pytest.raises(Interrupted) as info:
        tr.train()
    assert info.value.signum == signum and info.value.checkpoint == out / "checkpoint.pt"
    state = load_checkpoint(out)
    assert (
        state["interrupted"] and state["counters"]["rollout"] == len(_rows(out / "progress.csv")) == info.value.rollout
    )
    resumed = resume(out)
    resumed.train()
    return state, resumed


def _ddpg(out, rollouts=3):
    tc = TrainConfig(rollouts=rollouts, seed=4, eval_every=1, eval_episodes=1, checkpoint_every=0, progress=False)
    return make_trainer("ddpg", "Pendulum-v1", get_algorithm("ddpg").config_cls().replace(**TINY), tc, out_dir=out)


# The n-th env step across training (200 per rollout) and evaluation (200 after each): drawn at random
# (1117: the last evaluation, 831: rollout 3), plus the first rollout's end and rollout 2's first step.
DDPG_CUTS = [int(n) for n in np.random.default_rng(15).integers(1, 1200, 2)] + [199, 401]


@pytest.mark.parametrize("n", DDPG_CUTS)
def test_ddpg_signal_at_a_random_step_resumes_bit_identically(tmp_path, n):
    signum = signal.SIGTERM if n % 2 else signal.SIGINT
    straight = _ddpg(tmp_path / "straight")
    straight.train()
    state, resumed = _interrupted_then_resumed(_ddpg, tmp_path / "cut", n, signum)
    assert state["counters"]["env_steps"] == 200 * state["counters"]["rollout"]  # the cut rollout's steps are not kept
    assert _rows(tmp_path / "cut" / "progress.csv") == _rows(tmp_path / "straight" / "progress.csv")
    assert_same(straight.state_dict(), resumed.state_dict())


def _guided(out, rollouts=10):
    from gddpg.guided import GuidedDDPGConfig

    tc = TrainConfig(rollouts=rollouts, seed=3, eval_every=3, eval_episodes=1, checkpoint_every=0, progress=False)
    return make_trainer("guided-ddpg", "lego-2x2", GuidedDDPGConfig(**GUIDED), tc, GUIDED_ENV, out)


# 10 rollouts of 8 steps (supervisor: rollouts 1-4 and 7-10 of the schedule), 3 evaluations of 8 steps;
# drawn at random (64: the last step of the evaluation after rollout 6), plus a supervisor (3) and an actor (45) rollout
@pytest.mark.parametrize("n", [int(n) for n in np.random.default_rng(12).integers(1, 104, 1)] + [3, 45])
def test_guided_signal_at_a_random_step_resumes_bit_identically(tmp_path, n):
    straight = _guided(tmp_path / "straight")
    straight.train()
    state, resumed = _interrupted_then_resumed(_guided, tmp_path / "cut", n, signal.SIGTERM if n % 2 else signal.SIGINT)
    assert state["counters"]["env_steps"] == 8 * state["counters"]["rollout"]
    assert _rows(tmp_path / "cut" / "progress.csv") == _rows(tmp_path / "straight" / "progress.csv")
    assert_same(straight.state_dict(), resumed.state_dict())


def test_signal_while_a_checkpoint_is_written_waits_for_it(tmp_path, monkeypatch):
    import gddpg.rl.trainer as trainer_mod

    original, calls = trainer_mod.atomic_save, []

    def signalling_save(obj, path):
        calls.append(Path(path).name)
        if len(calls) == 2:  # the periodic checkpoint of rollout 2
            os.kill(os.getpid(), signal.SIGTERM)
        return original(obj, path)

    monkeypatch.setattr(trainer_mod, "atomic_save", signalling_save)
    tc = TrainConfig(rollouts=3, seed=4, eval_every=0, eval_episodes=1, checkpoint_every=1, progress=False)
    tr = make_trainer("ddpg", "Pendulum-v1", get_algorithm("ddpg").config_cls().replace(**TINY), tc, out_dir=tmp_path)
    with pytest.raises(Interrupted):
        tr.train()
    assert calls == [
        "checkpoint.pt",
        "checkpoint.pt",
        "checkpoint.pt",
    ]  # rollout 1, rollout 2 (finished), the interrupt's
    assert load_checkpoint(tmp_path)["counters"]["rollout"] == 2 and not list(tmp_path.glob("*.tmp"))


def test_atomic_save_keeps_the_old_file_when_the_write_fails(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    atomic_save({"format": 1, "x": 1}, path)

    def failing(obj, f):
        f.write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(torch, "save", failing)
    with pytest.raises(KeyboardInterrupt):
        atomic_save({"format": 1, "x": 2}, path)
    monkeypatch.undo()
    assert torch.load(path, weights_only=False) == {"format": 1, "x": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.pt"]


def test_cli_sigterm_leaves_a_checkpoint_that_resumes_exactly(tmp_path):
    from gddpg.cli import main

    common = [
        "--algo",
        "ddpg",
        "--task",
        "Pendulum-v1",
        "--rollouts",
        "4",
        "--seed",
        "1",
        "--eval-every",
        "1",
        "--eval-episodes",
        "1",
        "--no-progress",
    ]
    common += ["--hidden-sizes", "16,16", "--batch-size", "16", "--learning-starts", "50"]
    assert main(["train", *common, "--out", str(tmp_path / "straight")]) == 0
    cut = tmp_path / "cut"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "gddpg", "train", *common, "--out", str(cut)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (
        (cut / "progress.csv").exists() and len(_rows(cut / "progress.csv")) >= 1
    ):
        time.sleep(0.02)
    time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # the run finished before the signal (a very fast machine): nothing to test
        pytest.skip("the run ended before SIGTERM arrived")
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert (
        "Traceback" not in err
        and "interrupted by SIGTERM" in err
        and "--resume" in err
        and str(cut / "checkpoint.pt") in err
    )
    assert main(["train", "--algo", "ddpg", "--out", str(cut), "--resume", "--no-progress"]) == 0
    assert _rows(cut / "progress.csv") == _rows(tmp_path / "straight" / "progress.csv")
    assert_same(load_checkpoint(cut)["agent"], load_checkpoint(tmp_path / "straight")["agent"])
