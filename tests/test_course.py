"""The notebook exercises' checks (gddpg.course.checks): each rejects plausible wrong answers, naming the wrong term, and accepts the right one.

WRONG lists, per check, the wrong answers it must reject (the course page's notebook table, docs/course/index.md
counts them); the reference solutions are also checked against the package's own
implementations (lqr, kl_divergence, the guided losses).
"""

from __future__ import annotations

import math
import statistics

import numpy as np
import pytest
import torch

import gddpg
from gddpg.course import ExerciseNotDone, ExerciseWrong, attempt, checks
from gddpg.course import solutions as sol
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
    "soft_update": (checks.check_soft_update, sol.soft_update, [(_soft_swapped, "swapped"), (_soft_hard, "hard update"), (_soft_not_in_place, "in place")]),
    "backward_step": (
        checks.check_backward_step,
        sol.backward_step,
        [(_backward_without_Vf, "V'f"), (_backward_without_Qxu_k, "Q_xu k"), (_backward_without_Qxu_K, "Q_xu K")],
    ),
    "step_kl": (checks.check_step_kl, sol.step_kl, [(_kl_at_mean, "state-spread"), (_kl_reversed, "KL(p_hat || p)")]),
    "eta_step": (checks.check_eta_step, sol.eta_step, [(_eta_swapped, "wrong way"), (_eta_arithmetic, "geometric mean")]),
    "w_to": (
        checks.check_w_to,
        sol.w_to,
        [(lambda c, n: c / (1 + n), "c / (1 + N_roll)"), (lambda c, n: 1 / (c + n), "1 / (c + N_roll)"), (lambda c, n: c / (c + n + 1), "off by one")],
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
    "w_to_from_log": (checks.check_w_to_from_log, sol.w_to_from_log, [(_w_all_rows, "supervisor's rollouts"), (_w_off_by_one, "current rollout")]),
    "median_over_seeds": (
        checks.check_median_over_seeds,
        sol.median_over_seeds,
        [(_median_dropping, "drops the unreached"), (_median_never_bound, "never reports a lower bound"), (_median_any_none, "every median")],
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
    with pytest.raises(ExerciseNotDone, match=f"exercise '{name}' is not written yet. exercise: write it"):
        check(_stub)


@pytest.mark.parametrize(("name", "i"), CASES)
def test_check_rejects_a_wrong_answer_naming_the_term(name, i):
    check, _, wrong = WRONG[name]
    fn, words = wrong[i]
    with pytest.raises(ExerciseWrong) as err:
        check(fn)
    assert words in str(err.value), str(err.value)
    assert str(err.value).startswith(f"{name}:")


def test_every_check_rejects_at_least_two_wrong_answers():
    assert all(len(wrong) >= 2 for _, _, wrong in WRONG.values())
    assert set(WRONG) | {"offset_zero_row"} == {n for n in dir(sol) if not n.startswith("_") and callable(getattr(sol, n)) and getattr(sol, n).__module__ == sol.__name__}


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
    dyn = LinearGaussianDynamics.time_invariant(rng.normal(size=(dX, dX)) * 0.5, rng.normal(size=(dX, dU)), T, cov=0.01 * np.eye(dX), x0_mean=np.ones(dX), x0_cov=np.eye(dX))

    def policy():
        a = rng.normal(size=(T, dU, dU))
        return LinearGaussianPolicy(rng.normal(size=(T, dU, dX)), rng.normal(size=(T, dU)), a @ np.swapaxes(a, 1, 2) + 0.3 * np.eye(dU))

    p, p_hat = policy(), policy()
    m = forward(p, dyn)
    total = sum(sol.step_kl(m.mu[t, :dX], m.sigma[t, :dX, :dX], p.K[t], p.k[t], p.cov[t], p_hat.K[t], p_hat.k[t], p_hat.cov[t]) for t in range(T))
    assert total == pytest.approx(kl_divergence(p, p_hat, dyn), rel=1e-9)


def test_eta_step_search_matches_constrained_update_kl():
    from gddpg.gps import LinearGaussianDynamics, LinearGaussianPolicy, QuadraticCost, constrained_update, kl_divergence, lqr

    T = 20
    dyn = LinearGaussianDynamics.time_invariant(np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0], [0.1]]), T, cov=1e-4 * np.eye(2), x0_mean=np.array([1.0, 0.0]), x0_cov=0.01 * np.eye(2))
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
    assert torch.allclose(sol.critic_loss_lower_bound(zero, zero, q_sup, q_to, 1.0), critic_supervision_loss(q_sup, q_to, "lower_bound"))
    assert torch.allclose(sol.critic_loss_printed(zero, zero, q_sup, q_to, 1.0), critic_supervision_loss(q_sup, q_to, "regression"))
    u, a = torch.randn(8, 6, generator=g), torch.randn(8, 6, generator=g)
    assert torch.allclose(sol.guided_actor_loss(torch.zeros(3), u, a, 1.0), actor_supervision_loss(u, a))


def test_attempt_swaps_in_the_reference_only_with_gddpg_solutions(monkeypatch):
    monkeypatch.delenv("GDDPG_SOLUTIONS", raising=False)
    assert attempt(_stub, "w_to") is _stub
    monkeypatch.setenv("GDDPG_SOLUTIONS", "1")
    assert attempt(_stub, "w_to") is sol.w_to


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
    from gddpg.rl.trainer import evaluate_policy

    env = gddpg.make_env(info["task"], **{**info["env_options"], "hole_offset": 0.0})
    finals = []
    _, success = evaluate_policy(agent, env, scaling, episodes, 1, final_infos=finals)
    return success, 1e3 * float(np.mean([f["insertion_depth"] for f in finals]))


def _row_without_options(agent, scaling, info, episodes):
    from gddpg.rl.trainer import evaluate_policy

    env = gddpg.make_env(info["task"], hole_offset=0.0)
    finals = []
    _, success = evaluate_policy(agent, env, scaling, episodes, 0, final_infos=finals)
    return success, 1e3 * float(np.mean([f["insertion_depth"] for f in finals]))


def _row_in_metres(agent, scaling, info, episodes):
    success, depth = sol.offset_zero_row(agent, scaling, info, episodes)
    return success, depth / 1e3


@pytest.mark.parametrize(("wrong", "words"), [(_row_wrong_seed, "seed 0"), (_row_without_options, "checkpoint's options"), (_row_in_metres, "wrong unit")])
def test_offset_zero_row_rejects(cartesian_agent, wrong, words):
    with pytest.raises(ExerciseWrong, match=words):
        checks.check_offset_zero_row(wrong, *cartesian_agent, 2)


def test_offset_zero_row_accepts_the_reference_and_stops_at_the_stub(cartesian_agent):
    assert "mean depth" in checks.check_offset_zero_row(sol.offset_zero_row, *cartesian_agent, 2)
    with pytest.raises(ExerciseNotDone, match="offset_zero_row"):
        checks.check_offset_zero_row(_stub, *cartesian_agent, 2)


# ----- the notebooks' exercise cells ------------------------------------------------------
NOTEBOOKS = __import__("pathlib").Path(__file__).resolve().parents[1] / "notebooks"
EXERCISES = {"00": 1, "01": 3, "02": 3, "03": 4, "04": 1, "05": 1, "06": 1}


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
        with pytest.raises(NotImplementedError, match="^exercise: "):
            fn(*[None] * len(inspect.signature(fn).parameters))
        check = "".join(cells[i + 1]["source"])
        assert "check" in tags[i + 1] and f"{fn.__name__} = course.attempt({fn.__name__}, " in check and "checks.check_" in check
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
