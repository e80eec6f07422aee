"""The notebook exercises' checks (gddpg.course.checks): each rejects plausible wrong answers, naming the wrong term,
and accepts the right one.

WRONG lists, per check, the wrong answers it must reject (the course page's notebook table, docs/course/index.md
counts them); the reference solutions are also checked against the package's own
implementations (lqr, kl_divergence, the guided losses).
"""

from __future__ import annotations

import math
import re
import statistics

import numpy as np
import pytest
import torch

import gddpg
from gddpg.course import ExerciseNotDone, ExerciseWrong, attempt, checks
from gddpg.course import solutions as sol
from gddpg.course.hints import HINTS
from gddpg.sim.env import SUCCESS_TOLERANCE

GEOMETRY = gddpg.make_env("lego-2x2").geometry


def _stub(*args, **kwargs):
    raise NotImplementedError("exercise: write it")


def _soft_swapped(target, source, tau):
    with torch.no_grad():
        for t, s in zip(target, source):
            t.copy_((1 - tau) * s + tau * t)


def _soft_hard(target, source, tau):
    with torch.no_grad():
        for t, s in zip(target, source):
            t.copy_(s)


def _soft_not_in_place(target, source, tau):
    return [tau * s + (1 - tau) * t for t, s in zip(target, source)]


def _backward_without_Vf(C, c, F, f, V_next, v_next, dX):
    return sol.backward_step(C, c, F, np.zeros_like(f), V_next, v_next, dX)


def _backward_without_Qxu_k(C, c, F, f, V_next, v_next, dX):
    K, k, V, v = sol.backward_step(C, c, F, f, V_next, v_next, dX)
    q = c + F.T @ (v_next + V_next @ f)
    return K, k, V, q[:dX]


def _backward_without_Qxu_K(C, c, F, f, V_next, v_next, dX):
    K, k, V, v = sol.backward_step(C, c, F, f, V_next, v_next, dX)
    return K, k, (C + F.T @ V_next @ F)[:dX, :dX], v


def _kl_at_mean(mu, S, K, k, cov, Kh, kh, covh):
    return sol.step_kl(mu, np.zeros_like(S), K, k, cov, Kh, kh, covh)


def _kl_reversed(mu, S, K, k, cov, Kh, kh, covh):
    return sol.step_kl(mu, S, Kh, kh, covh, K, k, cov)


def _eta_swapped(eta, kl, target, lo, hi):
    return sol.eta_step(eta, target, kl, lo, hi)


def _eta_arithmetic(eta, kl, target, lo, hi):
    _, lo, hi = sol.eta_step(eta, kl, target, lo, hi)
    return (lo + hi) / 2, lo, hi


def _median_dropping(values, ran):
    kept = [v for v in values if v is not None]
    return (statistics.median(kept) if kept else math.nan), False


def _median_never_bound(values, ran):
    return sol.median_over_seeds(values, ran)[0], False


def _median_any_none(values, ran):
    return sol.median_over_seeds(values, ran)[0], any(v is None for v in values)


def _w_all_rows(rows, c):
    return [c / (c + i) for i, r in enumerate(rows) if r["phase"] == "ddpg"]


def _w_off_by_one(rows, c):
    return [c / (c + k + 1) for k in range(sum(r["phase"] == "ddpg" for r in rows))]


def _update_online_target(agent, batch):
    checks.ddpg._ddpg_variant(agent, batch, online_target=True)


def _update_actor_first(agent, batch):
    checks.ddpg._ddpg_variant(agent, batch, actor_first=True)


def _update_no_zero_grad(agent, batch):
    checks.ddpg._ddpg_variant(agent, batch, zero=False)


def _update_no_targets(agent, batch):
    checks.ddpg._ddpg_variant(agent, batch, targets=False)


def _epoch(trainer, actor_always=False, linearize_always=False, n_roll_offset=0, insert=True, advance=True):
    """Alg. 1's epoch with one of five mistakes switched on (all off: the reference)."""
    from gddpg.guided import supervision_weight

    c, s = trainer.config, trainer.schedule
    for i in range(c.n_trajopt):
        S, row = yield from trainer.collect_samples(
            trainer.actor_controller() if i == 0 or actor_always else trainer.gps.policy
        )
        model = trainer.fit_dynamics(S)
        row.update(
            trainer.update_trajectory(S, trainer.linearize_actor(S) if i == 0 or linearize_always else None, model)
        )
        if advance:
            s.next_iteration(c.n_trajopt)
        yield row
    S, row = yield from trainer.collect_samples(trainer.gps.policy)
    if insert:
        row.update(trainer.insert_supervision(S))
    s.start_actor()
    yield row
    for _ in range(s.n_ddpg):
        yield trainer.actor_rollout(supervision_weight(c.c, s.n_roll + n_roll_offset))
    s.next_epoch(c.n_inc, c.epochs)


def _smooth_grad_plain(d, u, alpha):
    return (d / np.linalg.norm(d, axis=1, keepdims=True)).ravel(), 1e-4 * u / np.sqrt(u @ u + alpha)


def _smooth_grad_unweighted(d, u, alpha):
    return sol.smooth_cost_grad(d, u, alpha)[0], u / np.sqrt(u @ u + alpha)


def _smooth_grad_squared(d, u, alpha):
    return d.ravel(), sol.smooth_cost_grad(d, u, alpha)[1]


relu = torch.relu
# check name -> (the check, the reference, [(wrong answer, words its failure message must contain), ...])
WRONG = {
    "seated": (
        lambda fn: checks.check_seated(fn, GEOMETRY),
        sol.seated,
        [
            (lambda d, lat, g: d >= g.depth - SUCCESS_TOLERANCE, "lateral test"),
            (lambda d, lat, g: d >= g.depth and lat < g.hole_half_width, "0.5 mm tolerance"),
            (lambda d, lat, g: d >= g.depth - SUCCESS_TOLERANCE and lat < 2 * g.hole_half_width, "half-width"),
        ],
    ),
    "critic_target": (
        checks.check_critic_target,
        sol.critic_target,
        [
            (lambda r, d, q, g: r + g * q, "terminal"),
            (lambda r, d, q, g: (1 - d) * (r + g * q), "reward"),
            (lambda r, d, q, g: r + (1 - d) * q, "discount"),
        ],
    ),
    "actor_loss": (
        checks.check_actor_loss,
        sol.actor_loss,
        [
            (lambda c, a, o: c(o, a(o)).mean(), "sign"),
            (lambda c, a, o: -c(o, a(o).detach()).mean(), "no gradient reaches the actor"),
            (lambda c, a, o: -c(o, a(o)).sum(), "sums"),
        ],
    ),
    "soft_update": (
        checks.check_soft_update,
        sol.soft_update,
        [(_soft_swapped, "swapped"), (_soft_hard, "hard update"), (_soft_not_in_place, "in place")],
    ),
    "ddpg_update": (
        checks.check_ddpg_update,
        sol.ddpg_update,
        [
            (_update_online_target, "online networks"),
            (_update_actor_first, "before the critic"),
            (_update_no_zero_grad, "pile up"),
            (_update_no_targets, "never moved"),
        ],
    ),
    "assembly_cost": (
        checks.check_assembly_cost,
        sol.assembly_cost,
        [
            (lambda d, a: 1e-4 * np.linalg.norm(a) + float((d * d).sum()), "squares the distances"),
            (lambda d, a: 1e-4 * np.linalg.norm(a) + float(np.linalg.norm(d)), "one norm over all the points"),
            (lambda d, a: float(np.linalg.norm(d, axis=1).sum()), "leaves out the action term"),
            (lambda d, a: np.linalg.norm(a) + float(np.linalg.norm(d, axis=1).sum()), "misses the weight"),
        ],
    ),
    "smooth_cost_grad": (
        checks.check_smooth_cost_grad,
        sol.smooth_cost_grad,
        [
            (_smooth_grad_plain, "plain norm"),
            (_smooth_grad_unweighted, "action weight"),
            (_smooth_grad_squared, "squared distance"),
        ],
    ),
    "backward_step": (
        checks.check_backward_step,
        sol.backward_step,
        [(_backward_without_Vf, "V'f"), (_backward_without_Qxu_k, "Q_xu k"), (_backward_without_Qxu_K, "Q_xu K")],
    ),
    "step_kl": (checks.check_step_kl, sol.step_kl, [(_kl_at_mean, "state-spread"), (_kl_reversed, "KL(p_hat || p)")]),
    "eta_step": (
        checks.check_eta_step,
        sol.eta_step,
        [(_eta_swapped, "wrong way"), (_eta_arithmetic, "geometric mean")],
    ),
    "w_to": (
        checks.check_w_to,
        sol.w_to,
        [
            (lambda c, n: c / (1 + n), "c / (1 + N_roll)"),
            (lambda c, n: 1 / (c + n), "1 / (c + N_roll)"),
            (lambda c, n: c / (c + n + 1), "off by one"),
        ],
    ),
    "guided_epoch": (
        checks.check_guided_epoch,
        sol.guided_epoch,
        [
            (lambda t: _epoch(t, actor_always=True), "trainer.gps.policy"),
            (lambda t: _epoch(t, linearize_always=True), "linearize the actor only"),
            (lambda t: _epoch(t, n_roll_offset=1), "supervision_weight"),
            (lambda t: _epoch(t, insert=False), "R_1"),
            (lambda t: _epoch(t, advance=False), "next_iteration"),
        ],
    ),
    "action_bound": (
        checks.check_action_bound,
        sol.action_bound,
        [
            (lambda a, b, k: np.minimum(b, k * a.max(0)).clip(1e-6, None), "largest signed action"),
            (lambda a, b, k: np.full(a.shape[1], min(b, k * np.abs(a).max())), "one range"),
            (lambda a, b, k: k * np.abs(a).max(0), "does not cap"),
            (lambda a, b, k: np.minimum(b, k * np.abs(a).mean(0)), "averages"),
        ],
    ),
    "critic_loss_printed": (
        checks.check_critic_loss_printed,
        sol.critic_loss_printed,
        [
            (lambda q, y, qs, qt, w: ((y - q) ** 2).mean(), "only the DDPG term"),
            (sol.critic_loss_lower_bound, "one-sided"),
            (lambda q, y, qs, qt, w: ((y - q) ** 2).mean() + ((qs - qt) ** 2).mean(), "w_to"),
        ],
    ),
    "critic_loss_lower_bound": (
        checks.check_critic_loss_lower_bound,
        sol.critic_loss_lower_bound,
        [
            (lambda q, y, qs, qt, w: ((y - q) ** 2).mean(), "only the DDPG term"),
            (sol.critic_loss_printed, "as printed"),
            (lambda q, y, qs, qt, w: ((y - q) ** 2).mean() + w * (relu(qs - qt) ** 2).mean(), "wrong side"),
        ],
    ),
    "guided_actor_loss": (
        checks.check_guided_actor_loss,
        sol.guided_actor_loss,
        [
            (lambda q, u, a, w: -q.mean() - w * ((u - a) ** 2).sum(1).mean(), "printed sign"),
            (lambda q, u, a, w: -q.mean() + w * ((u - a) ** 2).mean(), "action dimensions"),
            (lambda q, u, a, w: -q.mean() + w * (u - a).norm(dim=1).mean(), "square"),
        ],
    ),
    "w_to_from_log": (
        checks.check_w_to_from_log,
        sol.w_to_from_log,
        [(_w_all_rows, "supervisor's rollouts"), (_w_off_by_one, "current rollout")],
    ),
    "median_over_seeds": (
        checks.check_median_over_seeds,
        sol.median_over_seeds,
        [
            (_median_dropping, "drops the unreached"),
            (_median_never_bound, "never reports a lower bound"),
            (_median_any_none, "every median"),
        ],
    ),
    "safe_success": (
        checks.check_safe_success,
        sol.safe_success,
        [
            (lambda f, lim: sum(x["success"] for x in f) / len(f), "counts every seated"),
            (lambda f, lim: sum(x["peak_force"] < lim for x in f) / len(f), "counts every gentle"),
            (lambda f, lim: sum(x["success"] and x["peak_force"] <= lim for x in f) / len(f), "exactly the limit"),
        ],
    ),
}
CASES = [(name, i) for name, (_, _, wrong) in WRONG.items() for i in range(len(wrong))]


@pytest.mark.parametrize("name", list(WRONG))
def test_check_accepts_the_reference(name, capsys):
    check, right, _ = WRONG[name]
    assert check(right).startswith(capsys.readouterr().out.removeprefix("correct: ").strip()[:10])


@pytest.mark.parametrize("name", list(WRONG))
def test_check_stops_at_the_stub_saying_what_to_write(name):
    check, _, _ = WRONG[name]
    with pytest.raises(
        ExerciseNotDone,
        match=rf"^finish exercise \d\d\.\d first: '{name}' is still the stub "
        rf"\(exercise: write it\); course\.hint\('{name}'\)",
    ):
        check(_stub)


@pytest.mark.parametrize(("name", "i"), CASES)
def test_check_rejects_a_wrong_answer_naming_the_term(name, i):
    check, _, wrong = WRONG[name]
    fn, words = wrong[i]
    with pytest.raises(ExerciseWrong) as err:
        check(fn)
    assert words in str(err.value), str(err.value)
    assert str(err.value).startswith(f"{name}:")


def test_the_epoch_without_mistakes_is_the_reference(capsys):
    assert "bit-identical" in checks.check_guided_epoch(_epoch)


def test_every_check_rejects_at_least_two_wrong_answers():
    assert all(len(wrong) >= 2 for _, _, wrong in WRONG.values())
    assert set(WRONG) | {"offset_zero_row"} == {
        n
        for n in dir(sol)
        if not n.startswith("_") and callable(getattr(sol, n)) and getattr(sol, n).__module__ == sol.__name__
    }


# ----- the references against the package ------------------------------------------
def test_backward_step_is_lqr_last_step():
    from gddpg.gps import LinearGaussianDynamics, QuadraticCost, lqr

    rng = np.random.default_rng(3)
    A, B = rng.normal(size=(3, 3)) * 0.5, rng.normal(size=(3, 2))
    dyn = LinearGaussianDynamics.time_invariant(A, B, 4, cov=1e-3 * np.eye(3), x0_mean=np.ones(3), x0_cov=np.eye(3))
    dyn.f[:] = rng.normal(size=dyn.f.shape)
    cost = QuadraticCost.time_invariant(np.diag([1.0, 2.0, 0.5]), 0.1 * np.eye(2), 4)
    cost.c[:] = rng.normal(size=cost.c.shape)
    opt, info = lqr(dyn, cost)
    t = 1
    K, k, V, v = sol.backward_step(cost.C[t], cost.c[t], dyn.F[t], dyn.f[t], info.V[t + 1], info.v[t + 1], 3)
    np.testing.assert_allclose(K, opt.K[t], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(k, opt.k[t], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(V, info.V[t], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(v, info.v[t], rtol=1e-8, atol=1e-12)


def test_step_kl_sums_to_kl_divergence():
    from gddpg.gps import LinearGaussianDynamics, LinearGaussianPolicy, forward, kl_divergence

    rng = np.random.default_rng(4)
    T, dX, dU = 5, 3, 2
    dyn = LinearGaussianDynamics.time_invariant(
        rng.normal(size=(dX, dX)) * 0.5,
        rng.normal(size=(dX, dU)),
        T,
        cov=0.01 * np.eye(dX),
        x0_mean=np.ones(dX),
        x0_cov=np.eye(dX),
    )

    def policy():
        a = rng.normal(size=(T, dU, dU))
        return LinearGaussianPolicy(
            rng.normal(size=(T, dU, dX)), rng.normal(size=(T, dU)), a @ np.swapaxes(a, 1, 2) + 0.3 * np.eye(dU)
        )

    p, p_hat = policy(), policy()
    m = forward(p, dyn)
    total = sum(
        sol.step_kl(m.mu[t, :dX], m.sigma[t, :dX, :dX], p.K[t], p.k[t], p.cov[t], p_hat.K[t], p_hat.k[t], p_hat.cov[t])
        for t in range(T)
    )
    assert total == pytest.approx(kl_divergence(p, p_hat, dyn), rel=1e-9)


def test_eta_step_search_matches_constrained_update_kl():
    from gddpg.gps import (
        LinearGaussianDynamics,
        LinearGaussianPolicy,
        QuadraticCost,
        constrained_update,
        kl_divergence,
        lqr,
    )

    T = 20
    dyn = LinearGaussianDynamics.time_invariant(
        np.array([[1.0, 0.1], [0.0, 1.0]]),
        np.array([[0.0], [0.1]]),
        T,
        cov=1e-4 * np.eye(2),
        x0_mean=np.array([1.0, 0.0]),
        x0_cov=0.01 * np.eye(2),
    )
    cost = QuadraticCost.time_invariant(np.diag([1.0, 0.1]), np.array([[0.01]]), T)
    p_hat, target = LinearGaussianPolicy.constant(T, 2, 1, 1.0), 0.2 * T
    eta, lo, hi = 1.0, 1e-8, 1e16
    for _ in range(60):
        kl = kl_divergence(lqr(dyn, cost, p_hat, eta=eta)[0], p_hat, dyn)
        if abs(kl - target) < 0.1 * target:
            break
        eta, lo, hi = sol.eta_step(eta, kl, target, lo, hi)
    assert abs(kl - target) < 0.1 * target
    assert abs(constrained_update(dyn, cost, p_hat, kl_target=target).kl - target) < 0.1 * target


def test_lower_bound_loss_is_gddpg_guided():
    from gddpg.guided import actor_supervision_loss, critic_supervision_loss

    g = torch.Generator().manual_seed(0)
    q_sup, q_to = torch.randn(16, generator=g), torch.randn(16, generator=g)
    zero = torch.zeros(4)
    assert torch.allclose(
        sol.critic_loss_lower_bound(zero, zero, q_sup, q_to, 1.0), critic_supervision_loss(q_sup, q_to, "lower_bound")
    )
    assert torch.allclose(
        sol.critic_loss_printed(zero, zero, q_sup, q_to, 1.0), critic_supervision_loss(q_sup, q_to, "regression")
    )
    u, a = torch.randn(8, 6, generator=g), torch.randn(8, 6, generator=g)
    assert torch.allclose(sol.guided_actor_loss(torch.zeros(3), u, a, 1.0), actor_supervision_loss(u, a))


def test_attempt_swaps_in_the_reference_only_with_gddpg_solutions(monkeypatch):
    monkeypatch.delenv("GDDPG_SOLUTIONS", raising=False)
    mine = attempt(sol.w_to, "w_to")
    assert (
        mine(3.0, 7) == sol.w_to(3.0, 7) and attempt(mine, "w_to") is mine
    )  # the learner's own function, wrapped once
    with pytest.raises(ExerciseNotDone, match="^finish exercise 03.1 first: 'w_to' is still the stub"):
        attempt(_stub, "w_to")(1.0, 0)  # a later cell calling an unfinished exercise

    def generator_stub(trainer):
        raise NotImplementedError("exercise: write it")
        yield  # a generator: the stub raises on the first next()

    with pytest.raises(ExerciseNotDone, match="^finish exercise 03.2 first"):
        list(attempt(generator_stub, "guided_epoch")(None))
    assert list(attempt(lambda n: (i for i in range(n)), "guided_epoch")(3)) == [0, 1, 2]
    monkeypatch.setenv("GDDPG_SOLUTIONS", "1")
    assert attempt(_stub, "w_to") is sol.w_to


def test_feedback_renders_as_one_line_in_ipython():
    for error in (ExerciseNotDone("finish exercise 01.1 first: x"), ExerciseWrong("critic_target: it misses gamma")):
        lines = error._render_traceback_()  # what IPython shows instead of the traceback
        assert (
            len(lines) == 1
            and "\n" not in lines[0]
            and lines[0].endswith(str(error))
            and type(error).__name__ in lines[0]
        )


def test_expect_is_one_line_with_numbers():
    from gddpg import course

    course.expect(True, "never shown")
    with pytest.raises(ExerciseWrong, match=r"^soft_update: differs: got 2 against expected 1 at element 1 of 2$"):
        course.expect(False, "soft_update: differs", np.array([1.0, 2.0]), np.array([1.0, 1.0]))


def test_an_unrecognised_wrong_answer_shows_got_against_expected_on_the_input():
    with pytest.raises(ExerciseWrong) as err:
        checks.check_critic_target(lambda r, d, q, g: r + 0.5 * g * (1 - d) * q)
    message = str(err.value)
    assert re.search(
        r"got -?\d[\d.e+-]* against expected -?\d[\d.e+-]* at element \d+ of 256 \(input: rew -?\d", message
    ), message
    with pytest.raises(ExerciseWrong, match=r"got -?\d[\d.e+-]* against expected -?\d[\d.e+-]* at element \d of 5"):
        checks.check_step_kl(lambda *a: 2 * sol.step_kl(*a))  # the KL without its 1/2


def test_hint_ladder_and_reveal_for_every_exercise(capsys):
    from gddpg.course import hint, reveal
    from gddpg.course.hints import HINTS

    assert set(HINTS) == set(WRONG) | {"offset_zero_row"}
    for name, entry in HINTS.items():
        assert len(entry.levels) == 3 and re.fullmatch(r"0[0-7]\.\d", entry.number)
        for level in (1, 2, 3):
            hint(name, level)
            assert capsys.readouterr().out.startswith(
                f"exercise {entry.number} ({name}), hint {level}/3: {entry.levels[level - 1]}"
            )
        assert f"def {name}(" in reveal(name) and f"def {name}(" in capsys.readouterr().out
    with pytest.raises(ValueError, match=r"level must be an integer in \[1, 3\]"):
        hint("w_to", 4)
    with pytest.raises(ValueError, match="unknown exercise"):
        reveal("nope")


# ----- 06: needs an agent ----------------------------------------------------------------
@pytest.fixture(scope="module")
def cartesian_agent():
    from gddpg.rl import DDPG, DDPGConfig, Scaling

    info = {"task": "lego-2x2", "env_options": {"action_mode": "cartesian", "horizon": 15}}
    env = gddpg.make_env(info["task"], **info["env_options"])
    agent = DDPG(env.observation_space.shape[0], env.action_space.shape[0], DDPGConfig(hidden_sizes=(16, 16)), seed=0)
    with torch.no_grad():
        for p in agent.actor.parameters():
            p.add_(0.3 * torch.randn_like(p))  # a policy that moves, so the episode seed changes the depth
    return agent, Scaling(env.observation_space, env.action_space), info


def _row_wrong_seed(agent, scaling, info, episodes):
    from gddpg.rl.episodes import evaluate_policy

    env = gddpg.make_env(info["task"], **{**info["env_options"], "hole_offset": 0.0})
    finals = []
    _, success = evaluate_policy(agent, env, scaling, episodes, 1, final_infos=finals)
    return success, 1e3 * float(np.mean([f["insertion_depth"] for f in finals]))


def _row_without_options(agent, scaling, info, episodes):
    from gddpg.rl.episodes import evaluate_policy

    env = gddpg.make_env(info["task"], hole_offset=0.0)
    finals = []
    _, success = evaluate_policy(agent, env, scaling, episodes, 0, final_infos=finals)
    return success, 1e3 * float(np.mean([f["insertion_depth"] for f in finals]))


def _row_in_metres(agent, scaling, info, episodes):
    success, depth = sol.offset_zero_row(agent, scaling, info, episodes)
    return success, depth / 1e3


@pytest.mark.parametrize(
    ("wrong", "words"),
    [(_row_wrong_seed, "seed 0"), (_row_without_options, "checkpoint's options"), (_row_in_metres, "wrong unit")],
)
def test_offset_zero_row_rejects(cartesian_agent, wrong, words):
    with pytest.raises(ExerciseWrong, match=words):
        checks.check_offset_zero_row(wrong, *cartesian_agent, 2)


def test_offset_zero_row_accepts_the_reference_and_stops_at_the_stub(cartesian_agent):
    assert "mean depth" in checks.check_offset_zero_row(sol.offset_zero_row, *cartesian_agent, 2)
    with pytest.raises(ExerciseNotDone, match="offset_zero_row"):
        checks.check_offset_zero_row(_stub, *cartesian_agent, 2)


# ----- the notebooks' exercise cells ------------------------------------------------------
NOTEBOOKS = __import__("pathlib").Path(__file__).resolve().parents[1] / "notebooks"
EXERCISES = {"00": 1, "01": 4, "02": 5, "03": 6, "04": 1, "05": 1, "06": 1, "07": 1}


FORMULA = re.compile(r"[=*+^]|\bsqrt\b|\bmean\(|\bsum\(|\bmax\(|\bmin\(|make_env|evaluate_policy|\w\(\w")


def _solution_lines(name):
    import inspect

    lines = inspect.getsource(getattr(sol, name)).splitlines()[1:]
    return [
        ln.split("#")[0].strip()
        for ln in lines
        if ln.strip() and not ln.strip().startswith(('"""', "#")) and len(ln.split("#")[0].strip()) > 12
    ]


@pytest.mark.parametrize("prefix", ["01", "02", "03"])
def test_notebooks_01_to_03_have_two_multi_line_exercises(prefix):
    names = [
        re.search(r"course.attempt\(\w+, \"(\w+)\"\)", "".join(c["source"])).group(1)
        for c in _cells(prefix)
        if "check" in c.get("metadata", {}).get("tags", [])
    ]
    assert sum(len(_solution_lines(n)) >= 2 for n in names) >= 2, names  # more than one line


def _cells(prefix):
    import json

    (path,) = NOTEBOOKS.glob(f"{prefix}_*.ipynb")
    return json.loads(path.read_text())["cells"]


@pytest.mark.parametrize(("prefix", "count"), list(EXERCISES.items()))
def test_notebook_exercises_are_stubs_followed_by_checks(prefix, count):
    import inspect
    import re

    cells = _cells(prefix)
    tags = [c.get("metadata", {}).get("tags", []) for c in cells]
    stubs = [i for i, t in enumerate(tags) if "exercise" in t]
    assert len(stubs) == count
    for i in stubs:
        source = "".join(cells[i]["source"])
        namespace = {}
        exec(source, namespace)  # a stub only defines the function
        (fn,) = [v for k, v in namespace.items() if callable(v) and not k.startswith("__")]
        with pytest.raises(NotImplementedError, match="^exercise: ") as stub:
            fn(*[None] * len(inspect.signature(fn).parameters))
        check = "".join(cells[i + 1]["source"])
        assert (
            "check" in tags[i + 1]
            and f"{fn.__name__} = course.attempt({fn.__name__}, " in check
            and "checks.check_" in check
        )
        assert not re.search(r"^\s*(assert |np\.testing\.)", check, re.M), (
            "a check cell tests with course.expect (one line), not assert"
        )
        name = re.search(rf"{fn.__name__} = course.attempt\({fn.__name__}, \"(\w+)\"\)", check).group(1)
        says = str(stub.value).removeprefix("exercise: ")
        # the stub says what to write, never how: no formula, no code, not the hint ladder's last rung
        assert not FORMULA.search(says) and HINTS[name].levels[-1] not in says, says
        assert not any(line in source for line in _solution_lines(name)), (
            f"{name}: the stub cell holds a line of the solution"
        )
        assert HINTS[name].number == f"{prefix}.{stubs.index(i) + 1}", (
            f"{name} is exercise {prefix}.{stubs.index(i) + 1} of its notebook"
        )
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    assert not re.search(r"\b(agent|trainer|env)\._[a-z]", code), "a notebook uses only public attributes"
    text = "".join(cells[0]["source"])
    assert "**What you will learn.**" in text and "**Prerequisites.**" in text and "**Run time**" in text
    assert "__FAST" not in text and "__FULL" not in text
    assert "".join(cells[-1]["source"]).startswith("## Summary") and "**Read next:**" in "".join(cells[-1]["source"])


def test_fast_mode_stamps_every_new_figure(monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gddpg import course

    monkeypatch.setattr(plt, "figure", plt.figure)  # restored after the test
    monkeypatch.setitem(course._STAMPING, "on", False)
    monkeypatch.setenv("FAST", "1")
    assert course.setup() is True
    fig, _ = plt.subplots()
    fig2 = plt.figure()
    assert [t.get_text() for t in fig.texts] == [course.FAST_STAMP] == [t.get_text() for t in fig2.texts]
    with course.unstamped():  # a figure of shipped results is one in fast mode too
        shipped, _ = plt.subplots()
    assert shipped.texts == [] and [t.get_text() for t in plt.figure().texts] == [course.FAST_STAMP]
    plt.close("all")
    monkeypatch.setenv("FAST", "0")
    assert course.setup() is False and "full mode" in capsys.readouterr().out


def test_a_notebook_without_solutions_stops_at_its_first_check_in_one_line(monkeypatch):
    """07 as shipped, in a real kernel: the first check stops the run, and the kernel shows one
    line, not a traceback.
    """
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    monkeypatch.delenv("GDDPG_SOLUTIONS", raising=False)
    monkeypatch.setenv("FAST", "1")
    (path,) = NOTEBOOKS.glob("07_*.ipynb")
    nb = nbformat.read(path, as_version=4)
    with pytest.raises(CellExecutionError):
        NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
        ).execute()
    (stopped,) = [
        c for c in nb.cells if c.cell_type == "code" and any(o.output_type == "error" for o in c.get("outputs", []))
    ]
    assert "check" in stopped.metadata.get("tags", [])
    (error,) = [o for o in stopped.outputs if o.output_type == "error"]
    assert (
        error.ename == "ExerciseNotDone"
        and len(error.traceback) == 1
        and "finish exercise 07.1 first" in error.traceback[0]
    )
