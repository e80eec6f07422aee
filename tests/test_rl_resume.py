"""Checkpoints: resume continues bitwise exactly, same seed gives the same curve, NaN guard, KeyboardInterrupt rolls
back.
"""

import csv

import pytest
import torch

from gddpg.algorithms import get_algorithm, load_agent, make_trainer, resume
from gddpg.rl import NonFiniteError, TrainConfig, load_checkpoint

TINY = dict(hidden_sizes=(32, 32), batch_size=32, learning_starts=100)
LOSSY = ("return", "critic_loss", "actor_loss", "q_target", "eval_return")


def _cfg(algo):
    return get_algorithm(algo).config_cls().replace(**TINY)


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _same_state(a, b):
    sa, sb = a.agent.state_dict(), b.agent.state_dict()
    for name in sa["nets"]:
        for k, v in sa["nets"][name].items():
            assert torch.equal(v, sb["nets"][name][k]), (name, k)
    for name in sa["optimizers"]:
        for pid, st in sa["optimizers"][name]["state"].items():
            for k, v in st.items():
                assert torch.equal(v, sb["optimizers"][name]["state"][pid][k]), (name, pid, k)
    for k, v in sa["extra_tensors"].items():
        assert torch.equal(v, sb["extra_tensors"][k])


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_resume_reproduces_uninterrupted_run_exactly(algo, tmp_path):
    tc = TrainConfig(
        rollouts=4, seed=3, eval_every=2, eval_episodes=1, checkpoint_every=2, keep_checkpoints=True, progress=False
    )
    full = make_trainer(algo, "Pendulum-v1", _cfg(algo), tc, out_dir=tmp_path / "full")
    full.train()
    ckpt = tmp_path / "full" / "checkpoint_000002.pt"
    assert load_checkpoint(ckpt)["counters"]["rollout"] == 2
    resumed = resume(ckpt, out_dir=tmp_path / "resumed")
    assert resumed.rollout == 2 and resumed.agent.updates == full.rows[1]["updates"]
    resumed.train()
    _same_state(full, resumed)
    a, b = _rows(tmp_path / "full" / "progress.csv")[2:], _rows(tmp_path / "resumed" / "progress.csv")
    assert [r["rollout"] for r in b] == ["3", "4"]
    for ra, rb in zip(a, b, strict=True):
        for k in LOSSY + ("env_steps", "updates"):
            assert ra.get(k) == rb.get(k), k  # bitwise: the CSV holds repr() of the floats


def test_same_seed_same_curve_other_seed_differs(tmp_path):
    tc = TrainConfig(rollouts=2, seed=5, eval_every=1, eval_episodes=1, progress=False)
    r1 = make_trainer("ddpg", "Pendulum-v1", _cfg("ddpg"), tc).train()
    r2 = make_trainer("ddpg", "Pendulum-v1", _cfg("ddpg"), tc).train()
    r3 = make_trainer(
        "ddpg",
        "Pendulum-v1",
        _cfg("ddpg"),
        TrainConfig(rollouts=2, seed=6, eval_every=1, eval_episodes=1, progress=False),
    ).train()
    key = lambda rows: [(r["return"], r["critic_loss"], r["actor_loss"], r["eval_return"]) for r in rows]
    assert key(r1) == key(r2)
    assert key(r1) != key(r3)


def test_resume_cuts_csv_back_to_checkpoint(tmp_path):
    out = tmp_path / "run"
    make_trainer(
        "td3",
        "Pendulum-v1",
        _cfg("td3"),
        TrainConfig(rollouts=2, eval_every=0, eval_episodes=1, checkpoint_every=1, progress=False),
        out_dir=out,
    ).train()
    # Pretend the run went one rollout past its checkpoint before dying: a stale row 3 (as wide as the header).
    width = len(_rows(out / "progress.csv")[0])
    with open(out / "progress.csv", "a", newline="") as f:
        f.write("3" + "," * (width - 1) + "\r\n")
    tr = resume(out, train=TrainConfig(rollouts=3, eval_every=0, eval_episodes=1, progress=False))
    tr.train()
    assert [r["rollout"] for r in _rows(out / "progress.csv")] == ["1", "2", "3"]
    # A fresh (not resumed) run in the same directory starts a new log.
    make_trainer(
        "td3",
        "Pendulum-v1",
        _cfg("td3"),
        TrainConfig(rollouts=1, eval_every=0, eval_episodes=1, progress=False),
        out_dir=out,
    ).train()
    assert [r["rollout"] for r in _rows(out / "progress.csv")] == ["1"]


def test_nan_guard_stops_and_keeps_last_good_checkpoint(tmp_path):
    out = tmp_path / "run"
    tr = make_trainer(
        "ddpg",
        "Pendulum-v1",
        _cfg("ddpg"),
        TrainConfig(rollouts=5, eval_every=0, eval_episodes=1, checkpoint_every=1, progress=False),
        out_dir=out,
    )
    original = tr.agent.update

    def poisoned(batch):
        out_ = original(batch)
        if tr.rollout == 2:  # during the third rollout the critic blows up
            with torch.no_grad():
                next(tr.agent.critic.parameters()).fill_(float("nan"))
        return out_

    tr.agent.update = poisoned
    with pytest.raises(NonFiniteError, match=r"rollout 3.*last good checkpoint is .*checkpoint.pt"):
        tr.train()
    state = load_checkpoint(out)
    assert state["counters"]["rollout"] == 2
    assert all(torch.isfinite(v).all() for v in state["agent"]["nets"]["critic"].values())
    assert len(_rows(out / "progress.csv")) == 2


def test_keyboard_interrupt_saves_checkpoint_and_resumes(tmp_path):
    out = tmp_path / "run"
    tr = make_trainer(
        "sac",
        "Pendulum-v1",
        _cfg("sac"),
        TrainConfig(rollouts=3, eval_every=0, eval_episodes=1, checkpoint_every=0, progress=False),
        out_dir=out,
    )
    step, calls = tr.env.step, [0]

    def interrupting(action):
        calls[0] += 1
        if calls[0] == 300:  # in the middle of rollout 2
            raise KeyboardInterrupt
        return step(action)

    tr.env.step = interrupting
    with pytest.raises(KeyboardInterrupt):
        tr.train()
    state = load_checkpoint(out)
    # rolled back to the end of rollout 1: the cut rollout's 99 steps, transitions and updates are dropped
    assert state["interrupted"] and state["counters"]["rollout"] == 1 and state["counters"]["env_steps"] == 200
    assert state["buffer"]["size"] == 200 and state["agent"]["updates"] == 200 - TINY["learning_starts"] + 1
    resumed = resume(out)
    rows = resumed.train()
    assert [r["rollout"] for r in rows] == [2, 3] and rows[-1]["env_steps"] == 600


def test_interrupt_during_evaluation_drops_the_rollout_and_redoes_it(tmp_path):
    out = tmp_path / "run"
    tr = make_trainer(
        "ddpg",
        "Pendulum-v1",
        _cfg("ddpg"),
        TrainConfig(rollouts=3, eval_every=2, eval_episodes=1, checkpoint_every=0, progress=False),
        out_dir=out,
    )

    def interrupted_evaluation(episodes=None):
        raise KeyboardInterrupt

    tr.evaluate = interrupted_evaluation
    with pytest.raises(KeyboardInterrupt):
        tr.train()
    assert load_checkpoint(out)["counters"]["rollout"] == 1  # rollout 2, whose evaluation was cut, is rolled back
    resumed = resume(out)
    resumed.train()
    logged = _rows(out / "progress.csv")
    assert [r["rollout"] for r in logged] == ["1", "2", "3"]  # no rollout missing from the log
    assert logged[1]["eval_return"] != "" and logged[2]["eval_return"] != ""  # rollout 2 was redone with its evaluation


def test_policy_export_acts_like_the_checkpoint_and_cannot_resume(tmp_path):
    from gddpg.rl.checkpoint import export_policy

    trainer = make_trainer(
        "ddpg",
        "Pendulum-v1",
        _cfg("ddpg"),
        TrainConfig(rollouts=1, eval_every=0, progress=False),
        None,
        tmp_path / "run",
    )
    trainer.train()
    policy = export_policy(tmp_path / "run", tmp_path / "policy.pt")
    assert (
        "buffer" not in load_checkpoint(policy)
        and policy.stat().st_size < (tmp_path / "run" / "checkpoint.pt").stat().st_size
    )
    (full, _, _), (slim, _, info) = load_agent(tmp_path / "run"), load_agent(policy)
    obs = torch.randn(8, 3).numpy()
    assert all((full.act(o, deterministic=True) == slim.act(o, deterministic=True)).all() for o in obs)
    assert info["counters"]["rollout"] == 1
    with pytest.raises(ValueError, match="policy-only export"):
        resume(policy)


def test_warm_start_loads_the_agent_exactly_and_starts_a_fresh_run(tmp_path):
    """A curriculum's next stage: the agent of another run (its deterministic policy acts the same), with an empty
    buffer and counters.
    """
    from gddpg.rl.checkpoint import export_policy

    tc = TrainConfig(rollouts=2, seed=1, eval_every=0, eval_episodes=2, progress=False)
    first = make_trainer("ddpg", "Pendulum-v1", _cfg("ddpg"), tc, None, tmp_path / "first")
    first.train()
    for source in (tmp_path / "first", export_policy(tmp_path / "first", tmp_path / "policy.pt")):
        nxt = make_trainer(
            "ddpg",
            "Pendulum-v1",
            _cfg("ddpg").replace(noise_sigma=0.05),
            TrainConfig(rollouts=1, seed=1, eval_every=0, eval_episodes=2, progress=False),
            None,
            tmp_path / "next",
        )
        nxt.warm_start(source)
        _same_state(first, nxt)
        assert (nxt.rollout, nxt.env_steps, len(nxt.buffer), nxt.agent.updates) == (0, 0, 0, first.agent.updates)
        assert (
            nxt.evaluate() == first.evaluate()
        )  # same deterministic policy, same evaluation episodes (the seed sets them)
        assert nxt.config.noise_sigma == 0.05 and nxt.init_from == str(source)
    nxt.train()
    assert load_checkpoint(tmp_path / "next")["init_from"] == str(source)
    kept = make_trainer("ddpg", "Pendulum-v1", _cfg("ddpg"), tc)
    kept.warm_start(tmp_path / "first", keep_replay=True)  # the old run's transitions too
    assert len(kept.buffer) == first.env_steps and torch.equal(
        kept.buffer.obs[: len(kept.buffer)], first.buffer.obs[: first.env_steps]
    )
    with pytest.raises(ValueError, match="holds no replay buffer"):
        make_trainer("ddpg", "Pendulum-v1", _cfg("ddpg"), tc).warm_start(tmp_path / "policy.pt", keep_replay=True)


def test_warm_start_bad_input_names_what_differs(tmp_path):
    make_trainer(
        "ddpg",
        "Pendulum-v1",
        _cfg("ddpg"),
        TrainConfig(rollouts=1, eval_every=0, progress=False),
        None,
        tmp_path / "run",
    ).train()
    with pytest.raises(ValueError, match="is a ddpg run; this run's algo is 'td3'"):
        make_trainer("td3", "Pendulum-v1", _cfg("td3"), TrainConfig(rollouts=1, progress=False)).warm_start(
            tmp_path / "run"
        )
    with pytest.raises(ValueError, match="is a ddpg run; this run's algo is 'td3'"):
        resume(tmp_path / "run", algo="td3")
    with pytest.raises(ValueError, match="hidden_sizes"):
        make_trainer(
            "ddpg", "Pendulum-v1", _cfg("ddpg").replace(hidden_sizes=(16, 16)), TrainConfig(rollouts=1, progress=False)
        ).warm_start(tmp_path / "run")
    with pytest.raises(ValueError, match="observation / action sizes 3 / 1"):
        make_trainer(
            "ddpg", "MountainCarContinuous-v0", _cfg("ddpg"), TrainConfig(rollouts=1, progress=False)
        ).warm_start(tmp_path / "run")
    trained = make_trainer("ddpg", "Pendulum-v1", _cfg("ddpg"), TrainConfig(rollouts=1, eval_every=0, progress=False))
    trained.train()
    with pytest.raises(ValueError, match="fresh run"):
        trained.warm_start(tmp_path / "run")


def test_a_warm_started_run_fills_its_buffer_with_the_loaded_policy_before_learning(tmp_path):
    """During learning_starts a loaded agent acts itself (here without noise: its deterministic action) and is not
    updated.
    """
    make_trainer(
        "ddpg",
        "Pendulum-v1",
        _cfg("ddpg"),
        TrainConfig(rollouts=2, eval_every=0, progress=False),
        None,
        tmp_path / "run",
    ).train()
    nxt = make_trainer(
        "ddpg",
        "Pendulum-v1",
        _cfg("ddpg").replace(noise_sigma=0.0, learning_starts=300),
        TrainConfig(rollouts=1, eval_every=0, progress=False),
    )
    nxt.warm_start(tmp_path / "run")
    updates = nxt.agent.updates
    nxt.train()  # one Pendulum episode: 200 steps, all before learning starts
    obs, act = nxt.buffer.obs[:200], nxt.buffer.act[:200]
    expected = torch.stack([torch.as_tensor(nxt.agent.act(o.numpy(), deterministic=True)) for o in obs]).float()
    assert nxt.agent.updates == updates and torch.equal(act, expected)


def test_a_log_begun_without_a_later_column_keeps_its_columns_on_resume(tmp_path):
    # a run begun by a gddpg whose log had no impact_speed column: its checkpoint records that log; the resumed
    # run appends rows in the log's own columns, so every row stays aligned with the header
    import hashlib

    tc = TrainConfig(rollouts=2, seed=1, checkpoint_every=1, keep_checkpoints=True, progress=False)
    make_trainer("ddpg", "Pendulum-v1", _cfg("ddpg"), tc, out_dir=tmp_path / "run").train()
    log, ckpt = tmp_path / "run" / "progress.csv", tmp_path / "run" / "checkpoint_000001.pt"
    state = torch.load(ckpt, weights_only=False)
    header, *lines = state["log"]["text"].splitlines(keepends=True)
    drop = header.rstrip("\r\n").split(",").index("impact_speed")
    old = "".join(
        ",".join(v for i, v in enumerate(line.rstrip("\r\n").split(",")) if i != drop) + "\r\n"
        for line in [header, *lines]
    )
    state["log"].update(text=old, sha256=hashlib.sha256(old.encode()).hexdigest())
    torch.save(state, ckpt)
    log.write_bytes(old.encode())
    resumed = resume(ckpt)
    resumed.train()
    rows = _rows(log)
    assert [r["rollout"] for r in rows] == ["1", "2"] and "impact_speed" not in rows[0]
    assert all(None not in r and None not in r.values() for r in rows)  # no row longer or shorter than the header
    assert rows[1]["updates"] == str(resumed.agent.updates)
