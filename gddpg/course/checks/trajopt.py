"""Checks of notebook 02 (GPS and iLQG): the backward step, the step KL, the dual step on eta, the assembly cost
and its smoothed gradient."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from gddpg.course import ExerciseWrong
from gddpg.course import solutions as ref
from gddpg.course.checks.compare import _call, _diagnose, _done


def _spd(rng: np.random.Generator, n: int, floor: float = 0.5) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T + floor * np.eye(n)


def _lq_step(seed: int, dX: int = 3, dU: int = 2):
    rng = np.random.default_rng(seed)
    C = _spd(rng, dX + dU)
    c = rng.normal(size=dX + dU)
    F = rng.normal(size=(dX, dX + dU)) * 0.7
    f = rng.normal(size=dX)
    V_next, v_next = _spd(rng, dX), rng.normal(size=dX)
    return C, c, F, f, V_next, v_next, dX


def check_backward_step(fn: Callable, seed: int = 0) -> str:
    """``fn(C, c, F, f, V_next, v_next, dX) -> (K, k, V, v)`` on a random step with nonzero c, f, v'."""
    args = _lq_step(seed)
    C, c, F, f, V_next, v_next, dX = args
    got = _call(fn, "backward_step", *args)
    if not isinstance(got, (tuple, list)) or len(got) != 4:
        raise ExerciseWrong("backward_step: return the tuple (K, k, V, v)")
    K, k, V, v = ref.backward_step(*args)
    Q = C + F.T @ V_next @ F
    q_no_Vf = c + F.T @ v_next
    q_no_c = F.T @ (v_next + V_next @ f)
    Quu, Qux = Q[dX:, dX:], Q[dX:, :dX]
    names = ("K", "k", "V", "v")
    mistakes = {
        "k": [
            ("your q misses the V'f term: q = c + F^T (v' + V' f)", -np.linalg.solve(Quu, q_no_Vf[dX:])),
            ("your q misses the cost's linear term c: q = c + F^T (v' + V' f)", -np.linalg.solve(Quu, q_no_c[dX:])),
            (
                "your k has the wrong sign: k = -Q_uu^-1 q_u",
                np.linalg.solve(Quu, (c + F.T @ (v_next + V_next @ f))[dX:]),
            ),
        ],
        "K": [
            ("your K has the wrong sign: K = -Q_uu^-1 Q_ux", np.linalg.solve(Quu, Qux)),
            ("your Q misses the F^T V' F term: Q = C + F^T V' F", -np.linalg.solve(C[dX:, dX:], C[dX:, :dX])),
        ],
        "V": [("your V misses the Q_xu K term: V = Q_xx + Q_xu K", Q[:dX, :dX])],
        "v": [
            ("your v misses the Q_xu k term: v = q_x + Q_xu k", (c + F.T @ (v_next + V_next @ f))[:dX]),
            (
                "your q misses the V'f term: q = c + F^T (v' + V' f)",
                q_no_Vf[:dX] + Q[:dX, dX:] @ (-np.linalg.solve(Quu, q_no_Vf[dX:])),
            ),
        ],
    }
    for name, mine, right in zip(names, got, (K, k, V, v)):
        _diagnose(
            "backward_step",
            np.asarray(mine, float),
            right,
            mistakes.get(name, []),
            f"your {name} differs from the backward pass (Q = C + F^T V' F, q = c + F^T (v' + V' f), ...)",
            rtol=1e-7,
            atol=1e-10,
        )
    return _done("K, k, V, v match on a random step with nonzero c, f and v'")


def _kl_case(seed: int, dX: int = 3, dU: int = 2):
    rng = np.random.default_rng(seed)
    return (
        rng.normal(size=dX),
        _spd(rng, dX, 0.3),
        rng.normal(size=(dU, dX)),
        rng.normal(size=dU),
        _spd(rng, dU, 0.3),
        rng.normal(size=(dU, dX)),
        rng.normal(size=dU),
        _spd(rng, dU, 0.3),
    )


def check_step_kl(fn: Callable, seed: int = 0) -> str:
    """``fn(mu_x, Sigma_x, K, k, cov, K_hat, k_hat, cov_hat) -> float`` on random controllers and state
    distributions."""
    cases = [_kl_case(seed + i) for i in range(5)]
    got = [float(_call(fn, "step_kl", *a)) for a in cases]
    expected = [ref.step_kl(*a) for a in cases]

    def without_sigma(mu, S, K, k, cov, Kh, kh, covh):
        return ref.step_kl(mu, np.zeros_like(S), K, k, cov, Kh, kh, covh)

    def no_logdet(mu, S, K, k, cov, Kh, kh, covh):
        P = np.linalg.inv(covh)
        dm = (K - Kh) @ mu + (k - kh)
        return 0.5 * (np.trace(P @ cov) - len(k) + dm @ P @ dm + np.trace((K - Kh).T @ P @ (K - Kh) @ S))

    def reversed_kl(mu, S, K, k, cov, Kh, kh, covh):
        return ref.step_kl(mu, S, Kh, kh, covh, K, k, cov)

    def no_dU(*a):
        return ref.step_kl(*a) + 0.5 * len(a[3])

    _diagnose(
        "step_kl",
        got,
        expected,
        [
            (
                "it misses the state-spread term tr(dK^T P_hat dK Sigma_x): the gains differ, so the KL depends on the "
                "whole state distribution, not only its mean",
                [without_sigma(*a) for a in cases],
            ),
            ("it misses the log-determinant term log|cov_hat| - log|cov|", [no_logdet(*a) for a in cases]),
            (
                "it computes KL(p_hat || p): eq. (13) is D_KL(p || p_hat), expectations under the new controller p, "
                "precision of p_hat",
                [reversed_kl(*a) for a in cases],
            ),
            ("it misses the -dU (the action dimension) inside the bracket", [no_dU(*a) for a in cases]),
        ],
        "differs from E_x KL(p(u|x) || p_hat(u|x)) on random steps",
        rtol=1e-7,
        where=lambda i: f"random step {i}, dU {len(cases[i][3])}",
    )
    return _done(f"E_x KL(p(u|x) || p_hat(u|x)) matches on {len(cases)} random steps")


def check_eta_step(fn: Callable, seed: int = 0) -> str:
    """``fn(eta, kl, kl_target, lo, hi) -> (eta, lo, hi)``: single steps, then a whole search on a monotone KL(eta)."""
    rng = np.random.default_rng(seed)
    steps = []
    for _ in range(20):
        lo, hi = 10 ** rng.uniform(-6, -1), 10 ** rng.uniform(1, 8)
        eta = math.sqrt(lo * hi) * 10 ** rng.uniform(-0.5, 0.5)
        kl, target = 10 ** rng.uniform(-1, 1), 1.0
        steps.append((eta, kl, target, lo, hi))
    got = [tuple(float(x) for x in _call(fn, "eta_step", *s)) for s in steps]
    expected = [ref.eta_step(*s) for s in steps]

    def swapped(eta, kl, target, lo, hi):
        return ref.eta_step(eta, target, kl, lo, hi)

    def arithmetic(eta, kl, target, lo, hi):
        _, lo, hi = ref.eta_step(eta, kl, target, lo, hi)
        return (lo + hi) / 2, lo, hi

    def no_bracket_update(eta, kl, target, lo, hi):
        return math.sqrt(lo * hi), lo, hi

    _diagnose(
        "eta_step",
        [list(x) for x in got],
        [list(x) for x in expected],
        [
            (
                "it moves eta the wrong way: the KL falls as eta grows, so KL above the target means eta is too "
                "*small* (lo = eta)",
                [list(swapped(*s)) for s in steps],
            ),
            (
                "it bisects eta linearly: eta spans many decades, so take the geometric mean sqrt(lo hi) (bisection in "
                "log eta)",
                [list(arithmetic(*s)) for s in steps],
            ),
            (
                "it never narrows the bracket: replace lo or hi by the current eta",
                [list(no_bracket_update(*s)) for s in steps],
            ),
        ],
        "the new (eta, lo, hi) differ from one log-bisection step of the dual (14)",
        rtol=1e-9,
    )
    # a whole dual search on KL(eta) = A / (1 + eta / b), decreasing in eta
    A, b, target = 50.0, 3.0, 5.0
    eta, lo, hi = 1.0, 1e-8, 1e16
    for _ in range(80):
        kl = A / (1 + eta / b)
        if abs(kl - target) < 0.1 * target:
            break
        eta, lo, hi = fn(eta, kl, target, lo, hi)
    kl = A / (1 + eta / b)
    if abs(kl - target) >= 0.1 * target:
        raise ExerciseWrong(
            f"eta_step: the search did not reach |KL - target| < 0.1 target in 80 steps (eta {eta:.3g}, KL {kl:.3g}, "
            f"target {target})"
        )
    return _done(f"log bisection reaches KL {kl:.2f} for target {target} (eta {eta:.3g})")


def _cost_cases(seed: int, n: int = 12):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        scale = 10 ** rng.uniform(-4, -2)  # 0.1 mm to 10 mm from the targets: inside and outside the smoothing scale
        out.append((rng.normal(size=(3, 3)) * scale, rng.uniform(-1, 1, 6) * (0.0 if k == 0 else 1.0)))
    return out


def check_assembly_cost(fn: Callable, seed: int = 0) -> str:
    """``fn(point_errors (P, 3), action (dU,)) -> float``, the paper's l(s, a), against
    :func:`gddpg.sim.cost.assembly_cost`."""
    from gddpg.sim.cost import ACTION_WEIGHT, assembly_cost

    cases = _cost_cases(seed)
    got = [float(_call(fn, "assembly_cost", d, a)) for d, a in cases]
    norm_a = [float(np.linalg.norm(a)) for _, a in cases]
    points = [float(np.linalg.norm(d, axis=1).sum()) for d, _ in cases]
    _diagnose(
        "assembly_cost",
        got,
        [assembly_cost(d, a) for d, a in cases],
        [
            (
                "it squares the distances: the paper's cost is the Euclidean norm of each point's error, not its "
                "square",
                [ACTION_WEIGHT * na + float((d * d).sum()) for (d, _), na in zip(cases, norm_a)],
            ),
            (
                "it takes one norm over all the points: the cost sums one norm per cost point (a row of point_errors)",
                [ACTION_WEIGHT * na + float(np.linalg.norm(d)) for (d, _), na in zip(cases, norm_a)],
            ),
            ("it leaves out the action term 1e-4 ||a|| (gddpg.sim.cost.ACTION_WEIGHT times the action's norm)", points),
            (
                "its action term misses the weight 1e-4 (gddpg.sim.cost.ACTION_WEIGHT)",
                [na + p for na, p in zip(norm_a, points)],
            ),
            (
                "its action term squares the norm: the paper's term is 1e-4 ||a||",
                [ACTION_WEIGHT * na**2 + p for na, p in zip(norm_a, points)],
            ),
        ],
        "differs from the paper's cost on random errors and actions",
        rtol=1e-9,
        atol=1e-12,
        where=lambda i: f"case {i}: point errors {np.round(cases[i][0] * 1e3, 3).tolist()} mm, |a| {norm_a[i]:.3f}",
    )
    return _done(f"l(s, a) = 1e-4 ||a|| + sum_p ||e_p|| on {len(cases)} random cases (errors 0.1-10 mm)")


def _fd_grad(f: Callable[[np.ndarray], float], x: np.ndarray, h: float) -> np.ndarray:
    g = np.zeros(x.size)
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        g[i] = (f(x + e.reshape(x.shape)) - f(x - e.reshape(x.shape))) / (2 * h)
    return g


def check_smooth_cost_grad(fn: Callable, seed: int = 0, alpha: float = 1e-6) -> str:
    """``fn(point_errors, action, alpha) -> (l_d (3P,), l_u (dU,))`` against central finite differences of
    :func:`gddpg.gps.cost.smooth_cost`."""
    from gddpg.gps.cost import smooth_cost
    from gddpg.sim.cost import ACTION_WEIGHT

    cases = _cost_cases(seed + 1, 6)
    got, fd = [], []
    for d, a in cases:
        out = _call(fn, "smooth_cost_grad", d, a, alpha)
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            raise ExerciseWrong(
                "smooth_cost_grad: return the pair (l_d, l_u): the gradient in the point errors and in the action"
            )
        got += [np.ravel(np.asarray(out[0], float)), np.ravel(np.asarray(out[1], float))]
        fd += [
            _fd_grad(lambda x, a=a: smooth_cost(x, a, ACTION_WEIGHT, alpha)[0], d, 1e-9),
            _fd_grad(lambda u, d=d: smooth_cost(d, u, ACTION_WEIGHT, alpha)[0], a, 1e-6),
        ]

    def wrong(l_d: Callable, l_u: Callable) -> list[np.ndarray]:
        return [v for d, a in cases for v in (np.ravel(l_d(d)), np.ravel(l_u(a)))]

    def right_u(u: np.ndarray) -> np.ndarray:
        return ACTION_WEIGHT * u / np.sqrt(u @ u + alpha)

    def right_d(d: np.ndarray) -> np.ndarray:
        return d / np.sqrt((d * d).sum(1, keepdims=True) + alpha)

    def unsmoothed(d: np.ndarray) -> np.ndarray:
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    _diagnose(
        "smooth_cost_grad",
        got,
        fd,
        [
            (
                "it differentiates the plain norm, d / ||d||: the smoothed norm sqrt(||d||^2 + alpha) has alpha in its "
                "derivative too (it matters within ~1 mm of the target)",
                wrong(unsmoothed, right_u),
            ),
            (
                "its l_u misses the action weight 1e-4 (gddpg.sim.cost.ACTION_WEIGHT)",
                wrong(right_d, lambda u: u / np.sqrt(u @ u + alpha)),
            ),
            (
                "it differentiates a squared distance: the cost is a (smoothed) norm, whose gradient has length below "
                "1",
                wrong(lambda d: d, right_u),
            ),
            (
                "its l_d has the wrong sign: the cost grows as a point moves away from its target",
                wrong(lambda d: -right_d(d), right_u),
            ),
        ],
        "differs from central finite differences of the smoothed cost",
        rtol=1e-5,
        atol=1e-7,
    )
    return _done(
        f"l_d and l_u agree with central finite differences of smooth_cost on {len(cases)} random cases (alpha "
        f"{alpha:g} m^2)"
    )
