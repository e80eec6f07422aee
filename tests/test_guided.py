"""Guided-DDPG against Alg. 1 and eqs. (15)-(16): the schedule, the buffers, the losses, resume."""

import copy
import csv
import math

import numpy as np
import pytest
import torch

from gddpg.algorithms import make_trainer, resume
from gddpg.guided import (
    VARIANTS,
    GuidedDDPG,
    GuidedDDPGConfig,
    GuidedTrainer,
    actor_supervision_loss,
    critic_supervision_loss,
    supervision_weight,
)
from gddpg.rl import DDPG, DDPGConfig, TrainConfig
from gddpg.rl.buffer import Batch

TINY = {
    "hidden_sizes": (32, 32),
    "batch_size": 16,
    "supervision_batch": 16,
    "trajopt_samples": 2,
    "n_trajopt": 2,
    "n_ddpg": 2,
    "n_inc": 1,
    "epochs": 2,
}
ENV = {"horizon": 8, "torque_scale": 0.01}


def tiny_trainer(out_dir=None, rollouts=30, **overrides):
    config = GuidedDDPGConfig(**{**TINY, **overrides})
    train = TrainConfig(rollouts=rollouts, eval_every=0, eval_episodes=1, checkpoint_every=1, progress=False, seed=3)
    return make_trainer("guided-ddpg", "lego-2x2", config, train, ENV, out_dir)


def test_supervision_weight_decays_as_in_the_paper():
    assert [supervision_weight(1.0, n) for n in range(4)] == [1.0, 0.5, 1 / 3, 0.25]
    assert supervision_weight(1.0, 1000) == pytest.approx(1 / 1001)  # "decays to 0.001 as N_roll = 1000"
    assert supervision_weight(100.0, 1000) == pytest.approx(100 / 1100)  # "c = 100 ... decay to 0.1"
    assert supervision_weight(0.0, 0) == 0.0


def test_schedule_buffers_and_weights_follow_algorithm_1():
    trainer = tiny_trainer(rollouts=30)
    assert isinstance(trainer, GuidedTrainer)
    rows = trainer.train()
    phases = [r["phase"] for r in rows]
    epoch0 = ["trajopt0"] * 2 + ["trajopt1"] * 2 + ["final"] * 2 + ["ddpg"] * 2  # lines 5-10, 11, 12 (N_ddpg = 2)
    epoch1 = ["trajopt0"] * 2 + ["trajopt1"] * 2 + ["final"] * 2 + ["ddpg"] * 3  # N_ddpg += N_inc (line 23)
    assert phases[:17] == epoch0 + epoch1
    assert all(p == "ddpg" for p in phases[17:])  # after EP epochs the actor explores on alone
    # w_to = c / (c + N_roll++) over the actor's rollouts (line 15); 0 once the supervisor is gone
    w = [r["w_to"] for r in rows if r["phase"] == "ddpg"]
    assert w[:5] == pytest.approx([supervision_weight(1.0, n) for n in range(5)])
    assert all(v == 0.0 for v in w[5:])
    # R_2 holds every transition (supervisor's and actor's); R_1 the final distributions' only (line 11)
    T = ENV["horizon"]
    assert len(trainer.buffer) == trainer.env_steps == 30 * T
    assert len(trainer.r1) == 2 * 2 * T  # 2 epochs x N samples x T
    # supervisor rollouts do no gradient update; each actor step does one
    updates = [r["updates"] for r in rows]
    assert updates[5] == 0 and updates[7] == 2 * T
    # the trajectory update of each sub-iteration is logged
    assert all(
        np.isfinite(r["kl"]) and r["kl_target"] > 0 for r in rows if r["phase"].startswith("trajopt") and "kl" in r
    )


def _batch(n=16, obs_dim=30, act_dim=6, seed=0):
    g = torch.Generator().manual_seed(seed)
    return Batch(
        torch.randn(n, obs_dim, generator=g),
        torch.rand(n, act_dim, generator=g) * 2 - 1,
        -torch.rand(n, generator=g),
        torch.randn(n, obs_dim, generator=g),
        torch.zeros(n),
    )


def _pair(**overrides):
    torch.manual_seed(0)
    ddpg = DDPG(30, 6, DDPGConfig(hidden_sizes=(32, 32)))
    torch.manual_seed(0)
    guided = GuidedDDPG(30, 6, GuidedDDPGConfig(hidden_sizes=(32, 32), **overrides))
    return ddpg, guided


def test_zero_weight_is_exactly_ddpg():
    ddpg, guided = _pair()
    batch = _batch()
    sup = (torch.randn(16, 30), torch.rand(16, 6) * 2 - 1, -torch.rand(16))
    a = ddpg.update(batch)
    b = guided.update(batch, sup, w_to=0.0)
    for k in ("critic_loss", "actor_loss", "q_target"):
        assert torch.equal(a[k], b[k])
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(ddpg.nets[name].parameters(), guided.nets[name].parameters(), strict=True):
            assert torch.equal(p, q)


def test_critic_supervision_regression_and_lower_bound_known_values():
    q, q_to = torch.tensor([-1.0, -3.0]), torch.tensor([-2.0, -2.0])
    assert critic_supervision_loss(q, q_to, "regression").item() == 1.0  # ((1)^2 + (-1)^2) / 2
    assert (
        critic_supervision_loss(q, q_to, "lower_bound").item() == 0.5
    )  # only the critic below Q^to counts: (0 + 1^2) / 2
    above = torch.tensor([-1.0, -0.5], requires_grad=True)
    critic_supervision_loss(above, q_to, "lower_bound").backward()
    assert torch.equal(above.grad, torch.zeros(2))  # a critic above the supervisor's value is left alone
    with pytest.raises(ValueError, match="critic_target must be one of lower_bound, regression"):
        GuidedDDPGConfig(critic_target="exact").validate()


# Q^to above the untrained critic (about 0) for the lower bound, below it for the regression: both pull the critic
# toward Q^to
@pytest.mark.parametrize(("critic_target", "q_value"), [("regression", -5.0), ("lower_bound", 5.0)])
def test_supervision_pulls_actor_toward_a_and_critic_toward_q_to(critic_target, q_value):
    batch = _batch()
    g = torch.Generator().manual_seed(1)
    obs, act, q_to = (
        torch.randn(16, 30, generator=g),
        torch.rand(16, 6, generator=g) * 2 - 1,
        torch.full((16,), q_value),
    )
    results = {}
    for w in (0.0, 1.0):
        _, agent = _pair(actor_lr=1e-2, critic_lr=1e-2, critic_target=critic_target)
        with torch.no_grad():
            before_u = actor_supervision_loss(agent.actor(obs), act).item()
            before_q = ((agent.critic(obs, act) - q_to) ** 2).mean().item()
        for _ in range(20):
            out = agent.update(batch, (obs, act, q_to), w_to=w)
        with torch.no_grad():
            results[w] = (
                actor_supervision_loss(agent.actor(obs), act).item(),
                ((agent.critic(obs, act) - q_to) ** 2).mean().item(),
            )
        if w > 0:
            assert {"critic_supervision", "actor_supervision"} <= set(out)
    assert results[1.0][0] < 0.5 * before_u and results[1.0][0] < results[0.0][0]  # actor moved toward a
    assert results[1.0][1] < 0.5 * before_q and results[1.0][1] < results[0.0][1]  # critic moved toward Q_to


def test_a_return_bound_clips_the_guided_target_as_ddpgs():
    """guided-DDPG's eq. (2) part clips at ``return_upper_bound`` exactly as DDPG's: at w_to = 0 the
    two updates agree.
    """
    torch.manual_seed(0)
    ddpg = DDPG(30, 6, DDPGConfig(hidden_sizes=(32, 32), return_upper_bound=0.0))
    torch.manual_seed(0)
    guided = GuidedDDPG(30, 6, GuidedDDPGConfig(hidden_sizes=(32, 32), return_upper_bound=0.0))
    for agent in (ddpg, guided):
        with torch.no_grad():
            agent.critic_target.net[-1].bias.fill_(5.0)  # overestimating: every target above 0 before the clip
    batch = _batch()
    a, b = ddpg.update(batch), guided.update(batch, None, w_to=0.0)
    assert torch.equal(a["critic_loss"], b["critic_loss"]) and torch.equal(a["q_target"], b["q_target"])
    assert b["q_target"].item() == 0.0  # r in (-1, 0) plus 0.99 x 5: every target clipped to the bound


def test_guidance_flags_switch_the_terms_off():
    _, agent = _pair(critic_guidance=False, actor_guidance=False)
    out = agent.update(_batch(), (torch.randn(16, 30), torch.zeros(16, 6), torch.zeros(16)), w_to=1.0)
    assert "critic_supervision" not in out and "actor_supervision" not in out


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_each_variant_runs_end_to_end_and_writes_log_and_checkpoint(tmp_path, variant):
    trainer = tiny_trainer(tmp_path, rollouts=12, **VARIANTS[variant])
    rows = trainer.train()
    assert len(rows) == 12 and (tmp_path / "checkpoint.pt").exists()
    with open(tmp_path / "progress.csv") as f:
        logged = list(csv.DictReader(f))
    assert len(logged) == 12 and {
        "rollout",
        "env_steps",
        "return",
        "success",
        "wall_time",
        "phase",
        "w_to",
        "eta",
    } <= set(logged[0])
    if VARIANTS[variant].get("trajopt") is False:
        assert all(r["phase"] == "ddpg" for r in logged) and len(trainer.r1) == 0


@pytest.mark.parametrize(
    ("split", "options"),
    [
        (9, {}),
        (11, {"supervisor_execution": "actor-residual"}),
        (9, {"supervisor_start": "supervisor"}),
        (11, {"control_limited": True}),
    ],
)
def test_resume_continues_identically(tmp_path, split, options):
    """Stopped inside a supervisor stage (9: epoch 1's first sub-iteration; 11: its second, which executes p_hat's
    change), the run resumes exactly.
    """
    full = tiny_trainer(tmp_path / "full", rollouts=16, **options).train()
    first = tiny_trainer(tmp_path / "split", rollouts=split, **options)
    first.train()
    assert first.pending  # a half-collected batch of supervisor samples is in the checkpoint
    assert first.p_hat is not None  # the linearized actor that the residual execution needs is in the checkpoint
    resumed = resume(
        tmp_path / "split",
        train=TrainConfig(rollouts=16, eval_every=0, eval_episodes=1, checkpoint_every=1, progress=False),
    )
    rest = resumed.train()
    assert len(rest) == 16 - split
    for a, b in zip(full[split:], rest, strict=True):
        a, b = copy.copy(a), copy.copy(b)
        a.pop("wall_time"), b.pop("wall_time")
        assert a == b


def test_cli_trains_evaluates_and_replays(tmp_path, capsys):
    from gddpg.cli import main

    out = tmp_path / "run"
    flags = [
        "--hidden-sizes",
        "32,32",
        "--batch-size",
        "16",
        "--supervision-batch",
        "16",
        "--trajopt-samples",
        "2",
        "--n-trajopt",
        "1",
        "--n-ddpg",
        "2",
        "--epochs",
        "1",
    ]
    assert (
        main(
            [
                "train",
                "--algo",
                "guided-ddpg",
                "--task",
                "lego-2x2",
                "--seed",
                "0",
                "--rollouts",
                "6",
                "--out",
                str(out),
                "--no-progress",
                "--env",
                "horizon=8",
                *flags,
            ]
        )
        == 0
    )
    assert (out / "progress.csv").exists() and (out / "checkpoint.pt").exists()
    capsys.readouterr()
    assert main(["evaluate", str(out), "--episodes", "2", "--clearance", "1e-5", "--hole-offset", "0.001"]) == 0
    printed = capsys.readouterr().out
    assert "success_rate" in printed and "mean_insertion_depth_mm" in printed
    assert main(["evaluate", str(out), "--episodes", "2", "--clearance", "-1"]) == 2  # bad input names the option
    assert "clearance" in capsys.readouterr().err
    assert main(["replay", str(out), "--out", str(tmp_path / "replay.html")]) == 0
    html = (tmp_path / "replay.html").read_text()
    assert "<html" in html.lower() and len(html) > 10_000


def test_supervision_buffer_rejects_non_finite_and_overflowing_values():
    from gddpg.guided import SupervisionBuffer

    buf = SupervisionBuffer(3, 2, 10)
    for bad in (np.nan, np.inf, -7e147):
        with pytest.raises(ValueError, match="supervision values must be finite float32"):
            buf.add(np.zeros((2, 3)), np.zeros((2, 2)), np.array([-1.0, bad]))
    assert len(buf) == 0  # nothing half-added
    buf.add(np.zeros((2, 3)), np.zeros((2, 2)), np.array([-1.0, -24.0]))
    assert len(buf) == 2 and buf.q[:2].tolist() == [-1.0, -24.0]


def test_implausible_supervision_known_cases():
    from gddpg.gps import LinearGaussianDynamics, LinearGaussianPolicy
    from gddpg.guided import ABSURD_Q_FACTOR, closed_loop_growth, implausible_supervision

    R = -np.full((2, 4), 0.24)  # return with the stationary tail at gamma 0.99: -24 at t = 0
    q = np.full((2, 4), -24.0)
    assert implausible_supervision(q, R, 0.99) is None
    assert implausible_supervision(q * ABSURD_Q_FACTOR * 0.99, R, 0.99) is None
    assert "Q^to reached -7e+147" in implausible_supervision(np.where(q < 0, -7e147, q), R, 0.99)
    assert "1 non-finite" in implausible_supervision(np.where(np.arange(8).reshape(2, 4) == 3, np.nan, q), R, 0.99)
    # the diagnosis: x' = 3 x + u under u = 0.5 x is a closed loop of radius 3.5
    dyn = LinearGaussianDynamics.time_invariant(np.array([[3.0]]), np.array([[1.0]]), 4)
    pol = LinearGaussianPolicy(np.full((4, 1, 1), 0.5), np.zeros((4, 1)), np.ones((4, 1, 1)))
    assert closed_loop_growth(dyn, pol) == pytest.approx((3.5, 0))
    assert "spectral radius up to 3.5" in implausible_supervision(np.full((2, 4), np.inf), R, 0.99, dyn, pol)


def test_absurd_supervision_is_a_logged_failure_of_the_epoch_not_a_crash(tmp_path, monkeypatch, caplog):
    import gddpg.gps.trajopt as guided

    monkeypatch.setattr(guided, "supervision_q_values", lambda *a, **k: np.full((2, ENV["horizon"]), -7e147))
    trainer = tiny_trainer(tmp_path, rollouts=17, q_method="quadratic")
    with caplog.at_level("WARNING", logger="gddpg.guided"):
        rows = trainer.train()
    assert len(rows) == 17 and len(trainer.r1) == 0  # both epochs ran; R_1 got nothing
    failed = [r for r in rows if r.get("supervision_error")]
    assert [r["epoch"] for r in failed] == [0, 1] and all(r["phase"] == "final" for r in failed)
    assert (
        "epoch 0: supervision skipped" in failed[0]["supervision_error"] and "-7e+147" in failed[0]["supervision_error"]
    )
    assert sum("supervision skipped" in m for m in caplog.messages) == 2
    with open(tmp_path / "progress.csv") as f:
        logged = list(csv.DictReader(f))
    assert sum(bool(r["supervision_error"]) for r in logged) == 2


def test_trajopt_noise_is_a_fraction_of_the_limits():
    trainer = tiny_trainer(rollouts=1)  # ENV torque_scale 0.01: 0.01 of the limits is an action std of 1
    np.testing.assert_allclose(trainer.noise_cov, np.eye(6))
    full = make_trainer(
        "guided-ddpg",
        "lego-2x2",
        GuidedDDPGConfig(**TINY),
        TrainConfig(rollouts=1, eval_every=0, progress=False),
        {"horizon": 8},
        None,
    )
    np.testing.assert_allclose(full.noise_cov, np.eye(6) * 1e-4)
    assert full.gps.cost_model.l2 == GuidedDDPGConfig().trajopt_l2 == 1000.0


def test_every_rollout_logs_its_peak_force_and_speed_supervisor_and_actor_alike():
    rows = tiny_trainer(rollouts=8).train()
    assert {r["phase"] for r in rows} == {"trajopt0", "trajopt1", "final", "ddpg"}
    for r in rows:
        assert r["peak_force"] > 0.0 and r["peak_speed"] > 0.0  # the tool's weight and the arm's motion at least
        assert r["protective_stop"] in (None, "force_limit", "speed_limit")


def test_supervisor_state_option_and_old_checkpoints_wrench_flag():
    assert (
        GuidedDDPGConfig.from_dict(
            {**GuidedDDPGConfig().to_dict(), "supervisor_state": "point-velocities"}
        ).supervisor_state
        == "point-velocities"
    )
    old = {k: v for k, v in GuidedDDPGConfig().to_dict().items() if k != "supervisor_state"}
    assert GuidedDDPGConfig.from_dict({**old, "wrench_in_state": True}).supervisor_state == "full"
    assert GuidedDDPGConfig.from_dict({**old, "wrench_in_state": False}).supervisor_state == "no-wrench"
    with pytest.raises(ValueError, match="supervisor_state must be one of no-wrench, point-velocities, full"):
        GuidedDDPGConfig(supervisor_state="wrench").validate()
    trainer = tiny_trainer(rollouts=1, supervisor_state="point-velocities")
    assert trainer.state_fn(trainer.env).size == 30  # 12 joint + 9 point errors + 9 point velocities


def test_supervisor_action_bound_is_k_times_r1s_largest_action_per_joint(tmp_path):
    """supervisor_action_bound = k: the actor's range becomes k max_i |a_ij| of R_1's first samples, and a checkpoint
    keeps it.
    """
    k = 2.0
    trainer = tiny_trainer(
        tmp_path / "run", rollouts=12, supervisor_action_bound=k
    )  # epoch 0: 4 trajopt, 2 final, 2 actor rollouts; then epoch 1's trajopt
    assert torch.equal(trainer.agent.actor.bound, torch.ones(6))  # the full range until R_1 is filled
    trainer.train()
    first = trainer.r1.act[: 2 * ENV["horizon"]].abs().max(dim=0).values.double()
    expected = torch.clamp(k * first, max=1.0).float()
    for actor in (trainer.agent.actor, trainer.agent.actor_target):
        assert torch.allclose(actor.bound, expected, rtol=1e-6)
    obs = trainer.r1.obs[:16]
    with torch.no_grad():
        assert bool((trainer.agent.actor(obs).abs() <= expected + 1e-7).all())
    # the supervisor's rollouts after R_1's first fill (epoch 1's stages) ran inside the same range
    late = trainer.buffer.act[: trainer.env_steps].abs()[(4 + 2 + 2) * ENV["horizon"] :]
    assert bool((late <= expected + 1e-6).all())
    resumed = resume(tmp_path / "run", train=TrainConfig(rollouts=12, eval_every=0, eval_episodes=1, progress=False))
    assert torch.equal(resumed.agent.actor.bound, trainer.agent.actor.bound)


def test_a_warm_started_run_keeps_the_loaded_actor_range(tmp_path):
    """gddpg train --init-from: R_1's first samples set the range of a fresh actor only; a loaded one keeps its own, and
    the supervisor runs inside it from the start.
    """
    first = tiny_trainer(tmp_path / "first", rollouts=12, supervisor_action_bound=0.3)
    first.train()
    loaded = first.agent.actor.bound.clone()
    assert torch.all(loaded < 1.0)
    nxt = tiny_trainer(
        tmp_path / "next", rollouts=8, supervisor_action_bound=0.3
    )  # epoch 0: 4 trajopt, 2 final, 2 actor rollouts
    nxt.warm_start(tmp_path / "first")
    nxt.train()
    assert len(nxt.r1) == 2 * ENV["horizon"]  # R_1 was filled afresh...
    assert torch.equal(nxt.agent.actor.bound, loaded)  # ...and did not reset the range
    supervisor = nxt.buffer.act[: (4 + 2) * ENV["horizon"]].abs()
    assert bool((supervisor <= loaded + 1e-6).all())


def test_without_supervisor_action_bound_the_actor_keeps_the_full_range():
    trainer = tiny_trainer(rollouts=8, supervisor_action_bound=0.0)
    trainer.train()
    assert torch.equal(trainer.agent.actor.bound, torch.ones(6))
    with pytest.raises(ValueError, match="supervisor_action_bound"):
        GuidedDDPGConfig(supervisor_action_bound=-1.0).validate()


def test_a_checkpoint_that_predates_an_option_resumes_with_its_value_of_then(tmp_path):
    """Today's defaults (bounded actor, normalized critic) are new runs' only: an older checkpoint's config lacks them
    and keeps its behaviour.
    """
    from gddpg.guided.config import OPTIONS_BEFORE_THEY_EXISTED

    today = GuidedDDPGConfig()
    assert (today.supervisor_action_bound, today.normalize_critic_action) == (1.0, True)
    old = {k: v for k, v in today.to_dict().items() if k not in OPTIONS_BEFORE_THEY_EXISTED}
    resumed = GuidedDDPGConfig.from_dict(old)
    assert (resumed.supervisor_action_bound, resumed.normalize_critic_action) == (0.0, False)
    assert GuidedDDPGConfig.from_dict(today.to_dict()) == today  # a checkpoint of today keeps today's values
    # the critic scale follows the bound: with normalize on, the critic sees a / b once R_1 sets b
    trainer = tiny_trainer(
        tmp_path / "run", rollouts=12, supervisor_action_bound=0.3
    )  # the tiny env saturates: k < 1 keeps b < 1
    trainer.train()
    b = trainer.agent.actor.bound
    assert torch.all(b < 1.0)
    for critic in (trainer.agent.critic, trainer.agent.critic_target):
        assert torch.equal(critic.action_scale, b)


def test_residual_supervisor_is_the_actor_plus_the_updates_change():
    """u = u_theta(o) + (K - K_hat) x + (k - k_hat) + noise: with p = p_hat exactly the actor's controller, draw for
    draw.
    """
    from gddpg.gps import ActorController, LinearGaussianPolicy, ResidualActorController

    rng = np.random.default_rng(0)
    T, dX, dU = 3, 4, 2
    p_hat = LinearGaussianPolicy(
        rng.standard_normal((T, dU, dX)), rng.standard_normal((T, dU)), np.repeat(np.eye(dU)[None], T, axis=0)
    )
    dK, dk = rng.standard_normal((T, dU, dX)), rng.standard_normal((T, dU))
    p = LinearGaussianPolicy(p_hat.K + dK, p_hat.k + dk, p_hat.cov)
    actor = lambda o: np.tanh(o[:dU])
    noise = np.diag([0.04, 0.09])
    x, o = rng.standard_normal(dX), rng.standard_normal(5)
    same = ResidualActorController(actor, p_hat, p_hat, noise).act(1, x, o, np.random.default_rng(5))
    assert np.array_equal(same, ActorController(actor, noise).act(1, x, o, np.random.default_rng(5)))
    z = np.random.default_rng(5).standard_normal(dU)
    moved = ResidualActorController(actor, p, p_hat, noise).act(2, x, o, np.random.default_rng(5))
    assert np.allclose(moved, actor(o) + dK[2] @ x + dk[2] + np.linalg.cholesky(noise) @ z)
    with pytest.raises(ValueError, match="same"):
        ResidualActorController(actor, LinearGaussianPolicy.constant(T + 1, dX, dU, 1.0), p_hat, noise)


def test_actor_guidance_in_the_actors_units_divides_by_its_range():
    """``actor_guidance_units="range"``: eq. (16)'s term is mean ||(u - a) / b||^2, the "env" term over b^2 for a
    uniform b.
    """
    batch = _batch()
    g = torch.Generator().manual_seed(2)
    b = torch.tensor([0.05, 0.1, 0.05, 0.02, 0.05, 0.04])
    obs, act, q_to = (
        torch.randn(16, 30, generator=g),
        (torch.rand(16, 6, generator=g) * 2 - 1) * b,
        torch.full((16,), -1.0),
    )
    terms = {}
    for units in ("env", "range"):
        _, agent = _pair(actor_guidance_units=units)
        agent.set_action_bound(b.numpy())
        with torch.no_grad():
            u = agent.actor(obs)
        terms[units] = (agent.update(batch, (obs, act, q_to), w_to=0.5)["actor_supervision"].item(), u)
    u = terms["range"][1]
    assert math.isclose(terms["range"][0], (((u - act) / b) ** 2).sum(dim=1).mean().item(), rel_tol=1e-5)
    assert math.isclose(terms["env"][0], ((u - act) ** 2).sum(dim=1).mean().item(), rel_tol=1e-5)
    with pytest.raises(ValueError, match="actor_guidance_units"):
        GuidedDDPGConfig(actor_guidance_units="joint").validate()


def test_final_rows_log_q_to_beside_the_samples_own_return():
    """The final sampling's row carries Q^to at t = 0 and the samples' Monte Carlo return: equal when Q^to is that
    return.
    """
    rows = tiny_trainer(
        rollouts=6, q_method="monte_carlo"
    ).train()  # epoch 0: 4 trajopt rollouts, then the 2 final ones
    final = [r for r in rows if r["phase"] == "final" and r.get("q_to") is not None]
    assert len(final) == 1 and final[0]["q_to"] == final[0]["q_mc"] and final[0]["q_mc"] < 0
    quadratic = [r for r in tiny_trainer(rollouts=6, q_method="quadratic").train() if r.get("q_to") is not None]
    assert len(quadratic) == 1 and np.isfinite(quadratic[0]["q_mc"]) and quadratic[0]["q_to"] != quadratic[0]["q_mc"]


def test_with_the_stop_on_the_supervisor_meets_a_soft_stop():
    # the supervisor's noise (1 % of the torque limits) passes the 15 mm/s speed limit within its first steps
    from gddpg import make_env
    from gddpg.rl.episodes import episode_seed

    env = {**ENV, "protective_stop": True}
    train = TrainConfig(rollouts=8, eval_every=0, eval_episodes=1, progress=False, seed=3)
    trainer = make_trainer("guided-ddpg", "lego-2x2", GuidedDDPGConfig(**TINY), train, env, None)
    rows = trainer.train()
    supervisor = rows[:6]
    assert [r["phase"] for r in supervisor] == ["trajopt0"] * 2 + ["trajopt1"] * 2 + ["final"] * 2
    assert all(r["protective_stop"] == "speed_limit" and r["length"] < ENV["horizon"] for r in supervisor)
    # the optimizer's samples ran the whole horizon (its final ones are R_1's); R_2 kept each to its stop, terminal
    assert len(trainer.r1) == 2 * ENV["horizon"]
    ends = np.cumsum([r["length"] for r in rows])
    assert len(trainer.buffer) == ends[-1] == trainer.env_steps
    done = trainer.buffer.done[: ends[-1]].numpy()
    assert done[ends[:6] - 1].tolist() == [1.0] * 6 and done.sum() == 6 + sum(
        r["protective_stop"] is not None for r in rows[6:]
    )
    # each stop charged as the env charges one: the rest of the horizon at no less than the start's cost
    probe = make_env("lego-2x2", **env)
    for k, r in enumerate(supervisor):
        probe.reset(seed=episode_seed(3, 0, k))
        assert r["return"] < -(ENV["horizon"] - r["length"]) * probe.unwrapped._start_cost


@pytest.mark.parametrize("start", ["actor", "supervisor"])
def test_supervisor_start_picks_what_each_epochs_first_samples_execute(start):
    """Alg. 1 line 4 starts every epoch from the actor; ``supervisor_start="supervisor"`` starts epoch 1 on from the
    last final p, so its first update goes on from p (the trust region adapts) instead of from the linearized actor."""
    from gddpg.gps.policy import ActorController

    trainer = tiny_trainer(rollouts=17, supervisor_start=start)
    executed = []
    rollout = trainer.supervisor_rollout

    def spy(controller):
        executed.append((trainer.schedule.epoch, trainer.schedule.phase, controller, trainer.gps.policy))
        return rollout(controller)

    trainer.supervisor_rollout = spy
    trainer.train()
    first = [(e, c, p) for e, phase, c, p in executed if phase == "trajopt0"]
    assert len(first) == 4  # 2 epochs x N = 2
    assert all(isinstance(c, ActorController) for e, c, p in first if e == 0)  # epoch 0: the actor either way
    later = [(c, p) for e, c, p in first if e == 1]
    if start == "actor":
        assert all(isinstance(c, ActorController) for c, p in later)
    else:
        assert all(c is p for c, p in later)  # the final p of epoch 0, which its final samples ran
    history = trainer.gps.history  # one update per sub-iteration: epoch 1's first is the third
    assert history[0].predicted_improvement is None
    assert (history[2].predicted_improvement is not None) == (start == "supervisor")


def test_supervisor_start_from_p_needs_the_linear_execution():
    with pytest.raises(ValueError, match="supervisor_start='supervisor'.*supervisor_execution='linear'"):
        GuidedDDPGConfig(supervisor_start="supervisor", supervisor_execution="actor-residual").validate()
    with pytest.raises(ValueError, match="supervisor_start"):
        GuidedDDPGConfig(supervisor_start="p").validate()


def test_supervisor_check_measures_the_final_controller_and_leaves_the_run_as_it_is():
    """``supervisor_check`` rolls the final p out afresh: the run's own rows are the same without it, and the logged
    value is those rollouts' discounted return at t = 0 (every reward of the task is <= 0)."""
    rows_plain = tiny_trainer(rollouts=9).train()
    checked = tiny_trainer(rollouts=9, supervisor_check=2)  # made after the first run: each seeds torch when made
    rows_checked = checked.train()
    for a, b in zip(rows_plain, rows_checked, strict=True):
        a, b = copy.copy(a), copy.copy(b)
        a.pop("wall_time"), b.pop("wall_time")
        fresh = b.pop("q_fresh", None)
        assert a == b
        if b["phase"] == "final" and b.get("q_to") is not None:
            assert fresh is not None and math.isfinite(fresh) and fresh <= 0
    assert sum("q_fresh" in r for r in rows_checked) == 1  # one final sampling in 9 rollouts


def test_a_control_limited_supervisor_plans_inside_the_actors_range():
    """With ``control_limited``, once the actor's range b is set every update's mean command at the samples' mean
    states is inside +-b (the env's actions are in [-1, 1]); the unconstrained update's is not (b is a third of the
    final samples' largest actions here)."""
    for limited in (True, False):
        trainer = tiny_trainer(rollouts=13, control_limited=limited, supervisor_action_bound=0.3)
        trainer.train()
        b = trainer.agent.action_range()
        gps = trainer.gps
        nominal = gps.samples.X[:, :-1].mean(axis=0)
        mean = np.einsum("tux,tx->tu", gps.policy.K, nominal) + gps.policy.k
        inside = bool(np.all(np.abs(mean) <= b + 1e-9))
        assert inside == limited, (limited, float(np.max(np.abs(mean) / b)))
