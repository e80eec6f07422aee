"""gddpg sweep: entry and seed parsing, the layout and sweep.json, skip, exact resume on extension, failure isolation,
Ray.
"""

import csv
import json
import os
import platform
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from gddpg.cli import main
from gddpg.experiments.runs import find_runs
from gddpg.experiments.sweep import parse_entry, parse_seeds, plan, run_sweep
from gddpg.guided import VARIANTS

ENV = {"horizon": 20}
FAST = dict(
    env_options=ENV, eval_every=1, eval_episodes=1
)  # an evaluation every rollout: row 2 looks the same whether or not it was the last


def _rows(run_dir, drop=("wall_time",)):
    with open(run_dir / "progress.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


@pytest.mark.parametrize("core", ["Nehalem", "Sandybridge"])  # kernels every x86-64 CPU of the last decade runs
def test_the_recorded_blas_core_is_the_kernel_openblas_runs(core):
    """OPENBLAS_CORETYPE forces OpenBLAS's kernel at load time: the manifest must report the forced one, not a guess
    from the CPU.
    """
    from gddpg.experiments.sweep_manifest import cpu_numerics

    if platform.machine() not in ("x86_64", "AMD64") or cpu_numerics()["blas_core"] is None:
        pytest.skip("needs NumPy's own OpenBLAS on x86-64 (the kernel names are x86's)")
    code = "import json; from gddpg.experiments.sweep_manifest import cpu_numerics; print(json.dumps(cpu_numerics()))"
    out = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "OPENBLAS_CORETYPE": core},
        capture_output=True,
        text=True,
        check=True,
    )
    got = json.loads(out.stdout)
    assert got["blas_core"] == core and got["cpu"]


def test_entries_resolve_to_an_algorithm_and_config_overrides():
    assert parse_entry("ddpg") == ("ddpg", {})
    assert parse_entry("no-critic-guidance") == ("guided-ddpg", {"critic_guidance": False})
    assert parse_entry("ddpg-supervision-in-replay") == ("guided-ddpg", VARIANTS["ddpg-supervision-in-replay"])
    assert parse_entry("guided-ddpg:c=10") == ("guided-ddpg", {"c": 10.0})
    assert parse_entry("ddpg-schedule:c=100:n_ddpg=5") == ("guided-ddpg", {"trajopt": False, "c": 100.0, "n_ddpg": 5})
    assert parse_entry("td3:hidden_sizes=64x64:tau=0.01") == ("td3", {"hidden_sizes": (64, 64), "tau": 0.01})
    with pytest.raises(ValueError, match=r"'dqn'.*ddpg, guided-ddpg, sac, td3.*no-critic-guidance"):
        parse_entry("dqn")
    with pytest.raises(ValueError, match=r"ddpg has no config field 'c'; its fields are .*batch_size"):
        parse_entry("ddpg:c=10")
    with pytest.raises(ValueError, match="key=value"):
        parse_entry("ddpg:c")
    with pytest.raises(ValueError, match="directory"):
        parse_entry("ddpg:noise=a/b")


def test_seeds_parse_ranges_lists_and_single_ints():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,2,5") == [0, 2, 5]
    assert parse_seeds("3") == [3]
    assert parse_seeds("0-1,7") == [0, 1, 7]
    for bad, msg in (
        ("a", "non-negative integers"),
        ("-1", "non-negative integers"),
        ("4-2", "empty"),
        ("1,1", "twice"),
        ("", "non-negative"),
    ):
        with pytest.raises(ValueError, match=msg):
            parse_seeds(bad)


def test_sweep_writes_the_layout_skips_finished_runs_and_extends_exactly(tmp_path, capsys):
    out = tmp_path / "sweep"
    results = run_sweep(
        plan(["guided-ddpg:c=10", "ddpg"], [0, 1], "lego-2x2", 2, out, **FAST), workers=2, command="gddpg sweep test"
    )
    assert [(r.spec.label, r.spec.seed, r.status, r.rollouts) for r in results] == [
        ("guided-ddpg:c=10", 0, "done", 2),
        ("ddpg", 0, "done", 2),
        ("guided-ddpg:c=10", 1, "done", 2),
        ("ddpg", 1, "done", 2),
    ]
    runs = find_runs(out)
    # labels come back from the directory names, which have no ':' (Windows forbids it)
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["ddpg", "guided-ddpg@c=10"]
    assert runs == {
        label: [out / dirname / "seed0", out / dirname / "seed1"]
        for label, dirname in (("guided-ddpg:c=10", "guided-ddpg@c=10"), ("ddpg", "ddpg"))
    }
    for d in runs["ddpg"] + runs["guided-ddpg:c=10"]:
        assert {p.name for p in d.iterdir()} == {"progress.csv", "checkpoint.pt", "best.pt"}
        assert [r["rollout"] for r in _rows(d)] == ["1", "2"]
    manifest = json.loads((out / "sweep.json").read_text())
    assert (
        manifest["command"] == "gddpg sweep test" and manifest["task"] == "lego-2x2" and manifest["env_options"] == ENV
    )
    assert (
        manifest["algos"] == ["guided-ddpg:c=10", "ddpg"] and manifest["seeds"] == [0, 1] and manifest["rollouts"] == 2
    )
    assert manifest["eval_every"] == 1 and manifest["cpu_count"] >= 1 and manifest["torch"] and manifest["started"]
    assert set(manifest) >= {"cpu", "blas_core"}

    # the same sweep again: nothing to do, nothing touched
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != "sweep.json"}
    assert [r.status for r in run_sweep(plan(["guided-ddpg:c=10", "ddpg"], [0, 1], "lego-2x2", 2, out, **FAST))] == [
        "skipped"
    ] * 4
    assert before == {p: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != "sweep.json"}

    # other settings in the same directory are refused
    with pytest.raises(ValueError, match="env_options"):
        run_sweep(plan(["ddpg"], [0], "lego-2x2", 2, out, env_options={"horizon": 30}, eval_every=1, eval_episodes=1))
    with pytest.raises(ValueError, match="rollouts"):
        run_sweep(plan(["ddpg"], [0], "lego-2x2", 1, out, **FAST))

    # a larger budget resumes every run; the curve is the one a 3-rollout run gives from scratch
    assert [
        r.status for r in run_sweep(plan(["guided-ddpg:c=10", "ddpg"], [0, 1], "lego-2x2", 3, out, **FAST), workers=2)
    ] == ["done"] * 4
    fresh = tmp_path / "fresh"
    run_sweep(plan(["guided-ddpg:c=10", "ddpg"], [1], "lego-2x2", 3, fresh, **FAST), workers=2)
    for label in ("guided-ddpg@c=10", "ddpg"):
        assert [r["rollout"] for r in _rows(out / label / "seed1")] == ["1", "2", "3"]
        assert _rows(out / label / "seed1") == _rows(fresh / label / "seed1")
        assert _rows(out / label / "seed0") != _rows(fresh / label / "seed1")  # the seed matters
    assert json.loads((out / "sweep.json").read_text())["rollouts"] == 3


def test_a_failing_run_is_reported_and_the_others_finish(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = [
        "sweep",
        "--algos",
        "ddpg:batch_size=0,td3",
        "--seeds",
        "0",
        "--rollouts",
        "2",
        "--env",
        "horizon=20",
        "--eval-episodes",
        "1",
        "--out",
        str(out),
    ]
    assert main(argv) == 2  # a bad override is bad input, found before any run starts
    assert (
        "--algos entry 'ddpg:batch_size=0': batch_size must be an integer in [1" in capsys.readouterr().err
        and not out.exists()
    )
    (out / "ddpg" / "seed0").mkdir(parents=True)
    (out / "ddpg" / "seed0" / "checkpoint.pt").write_text("not a checkpoint")  # a run that fails when it starts
    argv[argv.index("ddpg:batch_size=0,td3")] = "ddpg,td3"
    assert main(argv) == 1
    summary = capsys.readouterr().out
    table = [line.split()[:4] for line in summary.splitlines()]
    assert ["ddpg", "0", "failed", "0"] in table and "cannot be read" in summary
    assert ["td3", "0", "done", "2"] in table
    assert [r["rollout"] for r in _rows(out / "td3" / "seed0")] == ["1", "2"]
    assert find_runs(out) == {"td3": [out / "td3" / "seed0"]}
    assert main(["sweep", "--algos", "dqn", "--rollouts", "2", "--out", str(out)]) == 2
    assert "unknown algorithm or variant 'dqn'" in capsys.readouterr().err


def test_sigterm_stops_a_background_sweep_with_checkpoints_and_a_rerun_resumes(tmp_path):
    out = tmp_path / "sweep"
    cmd = [
        sys.executable,
        "-m",
        "gddpg",
        "sweep",
        "--algos",
        "ddpg",
        "--rollouts",
        "150",
        "--env",
        "horizon=10",
        "--eval-every",
        "1000",
        "--checkpoint-every",
        "1000",
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    # started as a script's `cmd &` would be: SIGINT ignored
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    progress = out / "ddpg" / "seed0" / "progress.csv"
    deadline = time.monotonic() + 120
    while (
        not (progress.is_file() and len(progress.read_text().splitlines()) > 3)
        and time.monotonic() < deadline
        and proc.poll() is None
    ):
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stdout and "rerun the same command to resume" in stderr
    done = len(_rows(out / "ddpg" / "seed0"))
    assert 3 <= done < 150 and (out / "ddpg" / "seed0" / "checkpoint.pt").is_file()
    # the same command again resumes from the checkpoint: every rollout logged once, in order
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert [int(r["rollout"]) for r in _rows(out / "ddpg" / "seed0")] == list(range(1, 151))


@pytest.fixture
def local_ray(monkeypatch):
    """A Ray head on this machine (`make test` installs Ray), private to the test: its own token and session directory.

    Ray 2.61 authenticates every cluster with a token; ``RAY_AUTH_TOKEN`` gives it one without writing
    ``~/.ray/auth_token``. One CPU and no dashboard: the raylet must register within Ray's 30 s on 2 busy cores.
    """
    ray = pytest.importorskip("ray")
    session = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's Unix socket paths must fit 107 bytes
    monkeypatch.setenv("RAY_AUTH_TOKEN", secrets.token_hex(32))
    monkeypatch.setenv("RAY_TMPDIR", session)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)  # start a head here, never join another cluster
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()
        shutil.rmtree(session, ignore_errors=True)


def test_ray_runs_train_in_workers_and_come_back_into_the_layout(tmp_path, local_ray):
    out = tmp_path / "sweep"
    assert [r.status for r in run_sweep(plan(["ddpg"], [0], "lego-2x2", 2, out, **FAST), ray_address="local")] == [
        "done"
    ]
    assert local_ray.is_initialized()  # a sweep leaves the Ray it joined running
    assert [r.status for r in run_sweep(plan(["ddpg"], [0], "lego-2x2", 3, out, **FAST), ray_address="local")] == [
        "done"
    ]  # resumed from the sent checkpoint
    fresh = tmp_path / "fresh"
    run_sweep(plan(["ddpg"], [0], "lego-2x2", 3, fresh, **FAST), workers=1)
    assert {p.name for p in (out / "ddpg" / "seed0").iterdir()} == {"progress.csv", "checkpoint.pt", "best.pt"}
    assert _rows(out / "ddpg" / "seed0") == _rows(fresh / "ddpg" / "seed0")
