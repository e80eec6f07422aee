"""Checks of the notebook exercises: randomized inputs where every term matters, compared with the reference.

Each ``check_<name>(fn, ...)`` runs the learner's ``fn`` and raises
:class:`~gddpg.course.ExerciseNotDone` when it is still the stub, or
:class:`~gddpg.course.ExerciseWrong` naming the wrong term when its result
matches a known mistake (or, failing that, showing the largest difference as
got against expected, with the check's input there: :func:`got_vs_expected`).
On success it prints and returns a one-line summary. ``tests/test_course.py``
holds, per check, the wrong answers it must reject and the right one it accepts.
"""

from __future__ import annotations

import inspect
import math
import statistics
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from gddpg.course import ExerciseWrong, unfinished
from gddpg.course import solutions as ref
from gddpg.sim.env import SUCCESS_TOLERANCE


def _call(fn: Callable, name: str, *args: Any) -> Any:
    try:
        return fn(*args)
    except NotImplementedError as e:
        raise unfinished(name, str(e)) from None


def _as_np(x: Any) -> Any:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    if isinstance(x, (tuple, list)):
        return [_as_np(v) for v in x]
    return x


def _close(a: Any, b: Any, rtol: float = 1e-6, atol: float = 1e-9) -> bool:
    a, b = _as_np(a), _as_np(b)
    if isinstance(a, list) or isinstance(b, list):
        return (
            isinstance(a, list)
            and isinstance(b, list)
            and len(a) == len(b)
            and all(_close(x, y, rtol, atol) for x, y in zip(a, b))
        )
    try:
        a, b = np.asarray(a, float), np.asarray(b, float)
    except (TypeError, ValueError):
        return False
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=rtol, atol=atol, equal_nan=True))


def _flat(x: Any) -> np.ndarray | None:
    x = _as_np(x)
    try:
        if isinstance(x, list):
            return np.concatenate([np.ravel(np.asarray(_as_np(v), float)) for v in x]) if x else np.zeros(0)
        return np.ravel(np.asarray(x, float))
    except (TypeError, ValueError):
        return None


def got_vs_expected(got: Any, expected: Any, where: Callable[[int], str] | None = None) -> str:
    """Where ``got`` and ``expected`` differ most, in numbers: "got 0.412 against expected 0.824 at element 3 of 5
    (inputs)".

    Args:
        got: the learner's result (tensor, array, number, or a list/tuple of those).
        expected: the reference result, the same structure.
        where: element index -> a description of the check's input there (optional).
    """
    g, e = _flat(got), _flat(expected)
    if g is None:
        return f"got {type(_as_np(got)).__name__} {str(got)[:60]!r}, expected numbers"
    if g.shape != e.shape:
        shape = getattr(_as_np(got), "shape", None)
        got_shape = f" (shape {tuple(shape)})" if shape is not None else ""
        expected_shape = (
            f" (shape {tuple(np.shape(_as_np(expected)))})" if not isinstance(_as_np(expected), list) else ""
        )
        return f"got {g.size} numbers{got_shape}, expected {e.size}{expected_shape}"
    bad = np.abs(np.nan_to_num(g - e, nan=np.inf))
    i = int(np.argmax(bad))
    at = f" at element {i} of {e.size}" if e.size > 1 else ""
    inputs = f" (input: {where(i)})" if where is not None else ""
    return f"got {g[i]:.6g} against expected {e[i]:.6g}{at}{inputs}"


def _diagnose(
    name: str,
    got: Any,
    expected: Any,
    mistakes: list[tuple[str, Any]],
    otherwise: str,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    where: Callable[[int], str] | None = None,
) -> None:
    if _close(got, expected, rtol, atol):
        return
    for message, wrong in mistakes:
        if _close(got, wrong, rtol, atol):
            raise ExerciseWrong(f"{name}: {message}")
    raise ExerciseWrong(f"{name}: {otherwise}: {got_vs_expected(got, expected, where)}")


def _done(msg: str) -> str:
    print("correct:", msg)
    return msg


# ----- 00 ---------------------------------------------------------------------------
def check_seated(fn: Callable, geometry: Any, traces: list[dict] | tuple = (), n: int = 400, seed: int = 0) -> str:
    """``fn(depth, lateral, geometry) -> bool`` on random points around both thresholds, then on recorded traces."""
    rng = np.random.default_rng(seed)
    D, W = geometry.depth, geometry.hole_half_width
    depth = D - SUCCESS_TOLERANCE + rng.uniform(-1e-3, 1e-3, n)  # straddles the 0.5 mm tolerance
    lateral = rng.uniform(0.0, 3.0 * W, n)  # off-centre and tilted parts: inside and outside the opening
    got = np.array([bool(_call(fn, "seated", d, lat, geometry)) for d, lat in zip(depth, lateral)])
    expected = np.array([ref.seated(d, lat, geometry) for d, lat in zip(depth, lateral)])
    tol = depth >= D - SUCCESS_TOLERANCE
    inside = lateral < W
    mistakes = [
        (
            "it leaves out the lateral test: a brick at full depth but outside the opening "
            "(lateral >= geometry.hole_half_width) is not seated",
            tol,
        ),
        (
            "it leaves out the 0.5 mm tolerance: seated means depth >= geometry.depth - 0.5 mm "
            "(gddpg.sim.env.SUCCESS_TOLERANCE)",
            (depth >= D) & inside,
        ),
        (
            "its tolerance has the wrong sign: seated means depth >= geometry.depth - 0.5 mm, not + 0.5 mm",
            (depth >= D + SUCCESS_TOLERANCE) & inside,
        ),
        (
            "it compares the lateral error with the full width: the limit is the half-width, geometry.hole_half_width",
            tol & (lateral < 2 * W),
        ),
    ]
    if not np.array_equal(got, expected):
        for message, wrong in mistakes:
            if np.array_equal(got, wrong):
                raise ExerciseWrong(f"seated: {message}")
        i = int(np.flatnonzero(got != expected)[0])
        raise ExerciseWrong(
            f"seated: wrong at depth {depth[i] * 1e3:.3f} mm, lateral {lateral[i] * 1e3:.3f} mm (full depth "
            f"{D * 1e3:.1f} mm, half-width {W * 1e3:.2f} mm): expected {bool(expected[i])}"
        )
    for k, trace in enumerate(traces):
        mine = np.array([bool(fn(d, lat, geometry)) for d, lat in zip(trace["depth"], trace["lateral"])])
        if not np.array_equal(mine, np.asarray(trace["success"], bool)):
            t = int(np.flatnonzero(mine != np.asarray(trace["success"], bool))[0])
            raise ExerciseWrong(f"seated: disagrees with the env's info['success'] on trace {k} at step {t}")
    return _done(f"seated() agrees with the env's criterion on {n} random points and {len(traces)} recorded traces")


# ----- 01 ---------------------------------------------------------------------------
def check_critic_target(fn: Callable, seed: int = 0) -> str:
    """``fn(rew, done, next_q, gamma)`` on random batches with terminal and non-terminal transitions."""
    g = torch.Generator().manual_seed(seed)
    n = 256
    rew, next_q = torch.randn(n, generator=g), 2 + torch.randn(n, generator=g)
    done = (torch.rand(n, generator=g) < 0.3).float()
    gamma = 0.9 + 0.09 * float(torch.rand(1, generator=g))
    got = _call(fn, "critic_target", rew, done, next_q, gamma)
    expected = ref.critic_target(rew, done, next_q, gamma)
    _diagnose(
        "critic_target",
        got,
        expected,
        [
            ("it bootstraps through terminal transitions: multiply gamma Q' by (1 - done)", rew + gamma * next_q),
            (
                "it multiplies the reward by (1 - done) too: a terminal step still earns its reward r_j",
                (1 - done) * (rew + gamma * next_q),
            ),
            ("it misses the discount gamma on Q'", rew + (1 - done) * next_q),
            ("it bootstraps only at terminal states: use (1 - done), not done", rew + gamma * done * next_q),
        ],
        "differs from y = r + gamma (1 - done) Q' (eq. 2) on random batches",
        where=lambda i: (
            f"rew {float(rew[i]):.4g}, done {float(done[i]):.0f}, next_q {float(next_q[i]):.4g}, gamma {gamma:.4g}"
        ),
    )
    return _done(f"y = r + gamma (1 - done) Q' on {n} random transitions (gamma {gamma:.3f})")


class _Critic(torch.nn.Module):
    def __init__(self, obs_dim: int, act_dim: int):
        super().__init__()
        self.net = torch.nn.Sequential(torch.nn.Linear(obs_dim + act_dim, 16), torch.nn.Tanh(), torch.nn.Linear(16, 1))

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, act], dim=-1)).squeeze(-1)


def _actor_grads(loss_fn: Callable, seed: int) -> tuple[torch.Tensor, list[torch.Tensor | None], bool]:
    torch.manual_seed(seed)
    obs_dim, act_dim = 4, 2
    actor = torch.nn.Sequential(
        torch.nn.Linear(obs_dim, 16), torch.nn.Tanh(), torch.nn.Linear(16, act_dim), torch.nn.Tanh()
    )
    critic = _Critic(obs_dim, act_dim)
    with torch.no_grad():
        critic.net[-1].bias.fill_(1.5)  # Q well away from 0, so a sum and a mean differ clearly
    obs = torch.randn(64, obs_dim)
    loss = loss_fn(critic, actor, obs)
    if not isinstance(loss, torch.Tensor) or loss.dim() != 0:
        raise ExerciseWrong(
            f"actor_loss: return a scalar tensor (a loss to minimize); got {type(loss).__name__} "
            f"{getattr(loss, 'shape', '')}"
        )
    has_graph = loss.requires_grad
    if has_graph:
        loss.backward()
    return loss.detach(), [p.grad for p in actor.parameters()], has_graph


def check_actor_loss(fn: Callable, seed: int = 0) -> str:
    """``fn(critic, actor, obs) -> loss``: its value and its gradient in the actor's parameters (eq. 4)."""
    try:
        got, grads, has_graph = _actor_grads(fn, seed)
    except NotImplementedError as e:
        raise unfinished("actor_loss", str(e)) from None
    expected, ref_grads, _ = _actor_grads(ref.actor_loss, seed)

    def variant(f: Callable) -> torch.Tensor:
        return _actor_grads(f, seed)[0]

    _diagnose(
        "actor_loss",
        got,
        expected,
        [
            (
                "its sign is wrong: the actor *ascends* Q (eq. 3), so the loss to minimize is -mean Q(s, u(s))",
                variant(lambda c, a, o: c(o, a(o)).mean()),
            ),
            ("it sums over the batch: eq. (3) averages, (1/N) sum_j", variant(lambda c, a, o: -c(o, a(o)).sum())),
        ],
        "its value differs from -(1/N) sum_j Q(s_j, u_theta(s_j)) (eq. 3)",
    )
    if not has_graph or any(g is None for g in grads) or all(float(g.abs().sum()) == 0 for g in grads):
        raise ExerciseWrong(
            "actor_loss: no gradient reaches the actor: evaluate the critic at the actor's own action u_theta(s) "
            "(no .detach(), no torch.no_grad())"
        )
    if not all(torch.allclose(g, r, rtol=1e-5, atol=1e-8) for g, r in zip(grads, ref_grads)):
        raise ExerciseWrong(
            "actor_loss: right value, wrong gradient in the actor's parameters (eq. 4: grad_a Q grad_theta u)"
        )
    return _done("-mean Q(s, u(s)): value and actor gradient (eq. 4) match")


def check_soft_update(fn: Callable, seed: int = 0) -> str:
    """``fn(target, source, tau)`` must move the target lists in place by eq. (5)."""
    g = torch.Generator().manual_seed(seed)
    shapes = [(3, 4), (4,), (2, 2, 2)]
    source = [torch.randn(s, generator=g) for s in shapes]
    start = [torch.randn(s, generator=g) for s in shapes]
    tau = 0.05 + 0.2 * float(torch.rand(1, generator=g))
    target = [t.clone() for t in start]
    returned = _call(fn, "soft_update", target, source, tau)
    expected = [tau * s + (1 - tau) * t for s, t in zip(source, start)]
    if all(torch.equal(t, s) for t, s in zip(target, start)):
        hint = (
            " (it returned new tensors: write into the target ones, e.g. t.mul_(1 - tau).add_(tau * s) or t.copy_(...))"
            if returned is not None
            else ""
        )
        raise ExerciseWrong(f"soft_update: the target tensors did not change: update them in place{hint}")
    _diagnose(
        "soft_update",
        target,
        expected,
        [
            (
                "tau and 1 - tau are swapped: target <- tau source + (1 - tau) target, with tau small",
                [(1 - tau) * s + tau * t for s, t in zip(source, start)],
            ),
            (
                "it copies the source (a hard update): eq. (5) moves the target only a fraction tau toward the source",
                source,
            ),
        ],
        "the target differs from tau source + (1 - tau) target (eq. 5)",
    )
    return _done(f"target <- tau source + (1 - tau) target, in place (tau {tau:.3f})")


def _ddpg_case(seed: int):
    from gddpg.rl import DDPG, DDPGConfig
    from gddpg.rl.buffer import Batch

    torch.manual_seed(seed)
    obs_dim, act_dim, n = 5, 2, 32
    agent = DDPG(obs_dim, act_dim, DDPGConfig(hidden_sizes=(16, 16), tau=0.05, batch_size=n), seed=seed)
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():  # target networks that differ from the online ones, so a target from the wrong pair shows
        for p in [*agent.actor_target.parameters(), *agent.critic_target.parameters()]:
            p.add_(0.3 * torch.randn(p.shape, generator=g))
    batches = []
    for _ in range(3):  # three updates in a row: gradients left over from one update show in the next
        obs, next_obs = torch.randn(n, obs_dim, generator=g), torch.randn(n, obs_dim, generator=g)
        act, rew = torch.rand(n, act_dim, generator=g) * 2 - 1, -torch.rand(n, generator=g)
        batches.append(Batch(obs, act, rew, next_obs, (torch.rand(n, generator=g) < 0.3).float()))
    return agent, batches


def _params(agent: Any) -> list[torch.Tensor]:
    return [
        p.detach().clone()
        for net in (agent.actor, agent.critic, agent.actor_target, agent.critic_target)
        for p in net.parameters()
    ]


def _ddpg_variant(
    agent: Any,
    batch: Any,
    online_target: bool = False,
    actor_first: bool = False,
    targets: bool = True,
    zero: bool = True,
) -> None:
    c = agent.config
    with torch.no_grad():
        actor, critic = (agent.actor, agent.critic) if online_target else (agent.actor_target, agent.critic_target)
        y = ref.critic_target(batch.rew, batch.done, critic(batch.next_obs, actor(batch.next_obs)), c.gamma)

    def critic_step() -> None:
        if zero:
            agent.critic_opt.zero_grad()
        ((agent.critic(batch.obs, batch.act) - y) ** 2).mean().backward()
        agent.critic_opt.step()

    def actor_step() -> None:
        if zero:
            agent.actor_opt.zero_grad()
        ref.actor_loss(agent.critic, agent.actor, batch.obs).backward()
        agent.actor_opt.step()

    for step in (actor_step, critic_step) if actor_first else (critic_step, actor_step):
        step()
    if targets:
        ref.soft_update(
            [*agent.actor_target.parameters(), *agent.critic_target.parameters()],
            [*agent.actor.parameters(), *agent.critic.parameters()],
            c.tau,
        )


def check_ddpg_update(fn: Callable, seed: int = 0) -> str:
    """``fn(agent, batch)`` updates a DDPG agent in place by eqs. (2)-(5); three updates compared with
    ``DDPG.update``'s."""
    import copy

    agent, batches = _ddpg_case(seed)
    start = _params(agent)
    library = copy.deepcopy(agent)
    for b in batches:
        library.update(b)
    mine = copy.deepcopy(agent)
    for b in batches:
        _call(fn, "ddpg_update", mine, b)
    got, expected = _params(mine), _params(library)
    if all(torch.equal(a, b) for a, b in zip(got, start)):
        raise ExerciseWrong(
            "ddpg_update: the agent did not change: step its optimizers (agent.critic_opt, agent.actor_opt) and move "
            "its target networks"
        )

    def variant(**kw: bool) -> list[torch.Tensor]:
        a = copy.deepcopy(agent)
        for b in batches:
            _ddpg_variant(a, b, **kw)
        return _params(a)

    n_online = sum(1 for net in (agent.actor, agent.critic) for _ in net.parameters())
    if _close(got[:n_online], expected[:n_online], 1e-5, 1e-7) and all(
        torch.equal(a, b) for a, b in zip(got[n_online:], start[n_online:])
    ):
        raise ExerciseWrong(
            "ddpg_update: the target networks never moved: end with the soft update of eq. (5) for the actor's and the "
            "critic's targets"
        )
    _diagnose(
        "ddpg_update",
        got,
        expected,
        [
            (
                "its critic target uses the online networks: y comes from agent.actor_target and agent.critic_target "
                "(eq. 2), which trail the online ones",
                variant(online_target=True),
            ),
            (
                "it updates the actor before the critic: the critic regresses first, and the actor then ascends the "
                "critic just updated",
                variant(actor_first=True),
            ),
            (
                "its gradients pile up from one update to the next: zero each optimizer's gradients before its "
                "backward pass",
                variant(zero=False),
            ),
            (
                "the target networks never moved: end with the soft update of eq. (5) for the actor's and the critic's "
                "targets",
                variant(targets=False),
            ),
        ],
        "its parameters after three updates differ from DDPG.update's",
        rtol=1e-5,
        atol=1e-7,
    )
    return _done(
        f"three updates (critic, actor, targets) leave every parameter as DDPG.update does ({len(expected)} tensors, "
        f"tau {agent.config.tau})"
    )


# ----- 02 ---------------------------------------------------------------------------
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


# ----- 03 ---------------------------------------------------------------------------
def check_w_to(fn: Callable, seed: int = 0) -> str:
    """``fn(c, n_roll) -> float`` against :func:`gddpg.guided.supervision_weight` on random c and N_roll."""
    from gddpg.guided import supervision_weight

    rng = np.random.default_rng(seed)
    cs = [0.5, 1.0, 3.0, 10.0, 100.0, *rng.uniform(0.1, 200, 5)]
    ns = [0, 1, 2, 7, 100, 1000, *rng.integers(0, 5000, 5)]
    grid = [(float(c), int(n)) for c in cs for n in ns]
    got = [float(_call(fn, "w_to", c, n)) for c, n in grid]
    _diagnose(
        "w_to",
        got,
        [supervision_weight(c, n) for c, n in grid],
        [
            ("it is c / (1 + N_roll): the denominator is c + N_roll", [c / (1 + n) for c, n in grid]),
            (
                "it is 1 / (c + N_roll): the numerator is c, so that w_to = 1 at the first actor rollout",
                [1 / (c + n) for c, n in grid],
            ),
            (
                "it is off by one: the first actor rollout has N_roll = 0 and w_to = 1",
                [c / (c + n + 1) for c, n in grid],
            ),
        ],
        "differs from the reference weight",
        where=lambda i: f"c {grid[i][0]:.4g}, N_roll {grid[i][1]}",
    )
    return _done(f"w_to = c / (c + N_roll) on {len(grid)} (c, N_roll) pairs")


def tiny_guided_trainer(seed: int = 0, horizon: int = 20) -> Any:
    """A seeded guided-DDPG trainer small enough to run an epoch of Alg. 1 in seconds (the epoch check's, and notebook
    03's)."""
    from gddpg.algorithms import make_trainer
    from gddpg.guided import GuidedDDPGConfig
    from gddpg.rl import TrainConfig

    config = GuidedDDPGConfig(hidden_sizes=(32, 32), trajopt_samples=2, n_trajopt=2, n_ddpg=2, n_inc=1, epochs=2)
    return make_trainer(
        "guided-ddpg",
        "lego-2x2",
        config,
        TrainConfig(rollouts=50, eval_every=0, progress=False, seed=seed, checkpoint_every=0),
        {"horizon": horizon},
    )


_EPOCH_STEPS = (
    "actor_controller",
    "collect_samples",
    "fit_dynamics",
    "linearize_actor",
    "update_trajectory",
    "insert_supervision",
    "actor_rollout",
)


def _traced_epoch(trainer: Any, epoch: Callable, limit: int) -> tuple[list[tuple], list[dict]]:
    """Run ``epoch(trainer)`` with its steps recorded as (step, what it was given); stops after ``limit`` rows."""
    import itertools

    from gddpg.gps.policy import ActorController

    trace: list[tuple] = []

    def recorded(name: str, method: Callable) -> Callable:
        def call(*args: Any) -> Any:
            s = trainer.schedule
            if name == "collect_samples":
                arg = args[0]
                trace.append(
                    (
                        name,
                        "actor" if isinstance(arg, ActorController) else "p" if arg is trainer.gps.policy else "other",
                        s.stage,
                        s.iteration,
                    )
                )
            elif name == "update_trajectory":
                trace.append(
                    (
                        name,
                        "p_hat" if args[1] is not None else "None",
                        "model" if args[2] is not None else "no model",
                        s.iteration,
                    )
                )
            elif name == "actor_rollout":
                trace.append((name, round(float(args[0]), 12), s.n_roll))
            elif name in ("linearize_actor", "fit_dynamics", "insert_supervision"):
                trace.append((name, s.stage, s.iteration))
            return method(*args)

        return call

    for name in _EPOCH_STEPS:
        setattr(trainer, name, recorded(name, getattr(trainer, name)))
    out = epoch(trainer)
    rows = list(itertools.islice(out, limit)) if inspect.isgenerator(out) else list(out or [])[:limit]
    return trace, rows


_EPOCH_REFERENCE: dict[int, tuple] = {}


def check_guided_epoch(fn: Callable, seed: int = 0) -> str:
    """``fn(trainer)``, a generator of one epoch's rows from the trainer's six steps, against
    :meth:`GuidedTrainer.epoch` on a seeded tiny run."""
    if seed not in _EPOCH_REFERENCE:  # the library's epoch once per seed (a few seconds)
        t = tiny_guided_trainer(seed)
        trace, rows = _traced_epoch(t, lambda tr: type(tr).epoch(tr), 200)
        _EPOCH_REFERENCE[seed] = (
            trace,
            rows,
            [p.detach().clone() for p in t.agent.actor.parameters()],
            t.r1.q[: len(t.r1)].clone(),
            t.agent.actor.bound.clone(),
        )
    ref_trace, ref_rows, ref_actor, ref_q, ref_bound = _EPOCH_REFERENCE[seed]
    trainer = tiny_guided_trainer(seed)
    c = trainer.config
    try:
        trace, rows = _traced_epoch(trainer, fn, 3 * len(ref_rows))
    except NotImplementedError as e:
        raise unfinished("guided_epoch", str(e)) from None
    except (TypeError, AttributeError, ValueError, IndexError) as e:
        raise ExerciseWrong(f"guided_epoch: it raised {type(e).__name__}: {e}") from None
    for k, (mine, expected) in enumerate(zip(trace, ref_trace)):
        if mine == expected:
            continue
        step, want = expected[0], expected
        where = f"(step {k + 1} of the epoch, {want[0]})"
        if step == mine[0] == "collect_samples" and mine[1] == want[1]:
            raise ExerciseWrong(
                f"guided_epoch: the right call, but trainer.schedule stands at {mine[2:]}, expected {want[2:]} "
                f"(stage, sub-iteration) {where}: "
                "move it on at each loop's end (schedule.next_iteration(c.n_trajopt), schedule.start_actor())"
            )
        if mine[0] == "collect_samples" == step and want[1] == "actor":
            raise ExerciseWrong(
                "guided_epoch: the first sub-iteration samples the actor "
                f"(p_prev = trainer.actor_controller(), line 4), not {mine[1]!r} {where}"
            )
        if mine[0] == "collect_samples" == step and want[1] == "p":
            raise ExerciseWrong(
                "guided_epoch: after the first sub-iteration, and in the final stage, sample the supervisor's last p "
                f"(trainer.gps.policy), not the {mine[1]} {where}"
            )
        if (
            step == "linearize_actor"
            or mine[0] == "linearize_actor"
            or (mine[0] == step == "update_trajectory" and mine[1] != want[1])
        ):
            raise ExerciseWrong(
                "guided_epoch: linearize the actor only in the first sub-iteration (line 8); later p_hat is None, the "
                "trust region is around the last p"
            )
        if mine[0] == step == "update_trajectory":
            raise ExerciseWrong(
                "guided_epoch: pass update_trajectory the model that fit_dynamics returned for these samples (line 7)"
            )
        if step == "fit_dynamics":
            raise ExerciseWrong(
                "guided_epoch: fit the dynamics to each sub-iteration's samples (trainer.fit_dynamics(S), line 7) "
                f"before updating the trajectory {where}"
            )
        if step == "insert_supervision":
            raise ExerciseWrong(
                "guided_epoch: the final stage samples p and puts its samples into R_1 with their Q^to "
                "(trainer.insert_supervision(S), line 11)"
            )
        if mine[0] == step == "actor_rollout":
            raise ExerciseWrong(
                f"guided_epoch: actor rollout with N_roll {want[2]} took w_to {mine[1]:.4g}, expected {want[1]:.4g}: "
                "supervision_weight(c, trainer.schedule.n_roll)"
            )
        raise ExerciseWrong(
            f"guided_epoch: step {k + 1} of the epoch is {mine[0]}, expected {want[0]} (Alg. 1: {c.n_trajopt} "
            "sub-iterations, the final sampling, then the actor)"
        )
    if len(trace) != len(ref_trace):
        n_mine = sum(1 for t in trace if t[0] == "actor_rollout")
        n_ref = sum(1 for t in ref_trace if t[0] == "actor_rollout")
        if n_mine != n_ref:
            raise ExerciseWrong(
                f"guided_epoch: {n_mine} actor rollouts, expected N_ddpg = trainer.schedule.n_ddpg = {n_ref} (line 12)"
            )
        step = ref_trace[len(trace)][0] if len(trace) < len(ref_trace) else trace[len(ref_trace)][0]
        raise ExerciseWrong(
            f"guided_epoch: {len(trace)} steps, expected {len(ref_trace)} (first missing or extra: {step}; Alg. 1 has "
            f"{c.n_trajopt} sub-iterations)"
        )
    if len(rows) != len(ref_rows) or any("phase" not in r for r in rows):
        raise ExerciseWrong(
            f"guided_epoch: it yielded {len(rows)} rows, expected {len(ref_rows)}, each once: yield the row after each "
            "stage, and `yield from` collect_samples's rows"
        )
    returns, ref_returns = [r["return"] for r in rows], [r["return"] for r in ref_rows]
    _diagnose(
        "guided_epoch",
        returns,
        ref_returns,
        [],
        "its rollouts' returns differ from GuidedTrainer.epoch's",
        rtol=0,
        atol=0,
    )
    actor = [p.detach() for p in trainer.agent.actor.parameters()]
    if not (
        _close(actor, ref_actor, 0, 0)
        and torch.equal(trainer.r1.q[: len(trainer.r1)], ref_q)
        and torch.equal(trainer.agent.actor.bound, ref_bound)
    ):
        raise ExerciseWrong(
            "guided_epoch: same rollouts, but the actor or R_1 ends up differing from GuidedTrainer.epoch's"
        )
    phases = " ".join(r["phase"] for r in rows)
    return _done(f"{len(rows)} rollouts ({phases}) bit-identical to GuidedTrainer.epoch on a seeded tiny run")


def check_action_bound(fn: Callable, seed: int = 0) -> str:
    """``fn(actions (N, dU), action_bound, k) -> b (dU,)``, the bounded actor's range from R_1's first samples."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(8):
        n, dU = int(rng.integers(5, 40)), 6
        scale = 10 ** rng.uniform(-2.5, 0, dU)  # joints pushed at very different fractions of their limits
        a = rng.uniform(-1, 1, (n, dU)) * scale
        a[:, 0] = -np.abs(a[:, 0])  # a joint pushed only one way: its largest |a| is its most negative a
        cases.append((a, float(rng.choice([1.0, 0.3])), float(rng.uniform(0.5, 3.0))))
    got = []
    for a, b, k in cases:
        out = np.asarray(_call(fn, "action_bound", a, b, k), float)
        got.append(np.broadcast_to(out, (a.shape[1],)) if out.ndim == 0 else out)
    expected = [ref.action_bound(a, b, k) for a, b, k in cases]

    def each(f: Callable) -> list[np.ndarray]:
        return [np.broadcast_to(np.asarray(f(a, b, k), float), (a.shape[1],)) for a, b, k in cases]

    _diagnose(
        "action_bound",
        got,
        expected,
        [
            (
                "it takes the largest signed action: a joint pushed only one way has its range in the magnitude, "
                "max_i |a_ij|",
                each(lambda a, b, k: np.minimum(b, k * a.max(0)).clip(1e-6, None)),
            ),
            (
                "it gives every joint one range: b is per joint, the largest |a| on that joint (axis 0)",
                each(lambda a, b, k: np.minimum(b, k * np.abs(a).max())),
            ),
            (
                "it averages |a|: the range must hold every action the supervisor took, so take the largest",
                each(lambda a, b, k: np.minimum(b, k * np.abs(a).mean(0))),
            ),
            (
                "it does not cap the range: b never exceeds the configured action_bound",
                each(lambda a, b, k: k * np.abs(a).max(0)),
            ),
            (
                "it leaves out k (supervisor_action_bound), the factor on the supervisor's largest |a|",
                each(lambda a, b, k: np.minimum(b, np.abs(a).max(0))),
            ),
        ],
        "differs from the bounded actor's range",
        rtol=1e-9,
        atol=1e-12,
    )
    return _done(f"b = min(action_bound, k max_i |a_ij|) per joint on {len(cases)} random sets of samples")


def _critic_batch(seed: int):
    g = torch.Generator().manual_seed(seed)
    n_dd, n_to = 48, 32
    q_dd, y = torch.randn(n_dd, generator=g), torch.randn(n_dd, generator=g) - 1
    q_sup = torch.randn(n_to, generator=g)
    q_to = q_sup + 1.5 * torch.randn(n_to, generator=g)  # targets on both sides of the critic
    return q_dd, y, q_sup, q_to, 0.3 + 0.5 * float(torch.rand(1, generator=g))


def _critic_mistakes(args, printed: bool) -> list[tuple[str, Any]]:
    q_dd, y, q_sup, q_to, w = args
    ddpg = ((y - q_dd) ** 2).mean()
    reg = ((q_sup - q_to) ** 2).mean()
    below = (torch.relu(q_to - q_sup) ** 2).mean()
    above = (torch.relu(q_sup - q_to) ** 2).mean()
    out = [
        ("it returns only the DDPG term: add w_to times the supervision term over R1's samples", ddpg),
        ("it misses the weight w_to on the supervision term", ddpg + (reg if printed else below)),
        (
            "it sums the supervision term over the batch: (1/N_to) sum_i, a mean",
            ddpg + w * (((q_sup - q_to) ** 2).sum() if printed else (torch.relu(q_to - q_sup) ** 2).sum()),
        ),
    ]
    if printed:
        out.append(
            (
                "that is gddpg's one-sided variant max(0, Q^to - Q)^2: eq. (15) as printed regresses both ways, "
                "(Q(s_i, a_i) - Q_i^to)^2",
                ddpg + w * below,
            )
        )
    else:
        out += [
            (
                "that is eq. (15) as printed (two-sided): the lower-bound variant keeps only max(0, Q^to - Q)^2, where "
                "the critic is *below* Q^to",
                ddpg + w * reg,
            ),
            (
                "it penalizes the wrong side: the term is max(0, Q^to - Q)^2 (the critic below the supervisor's "
                "value), not max(0, Q - Q^to)^2",
                ddpg + w * above,
            ),
            ("it misses the square on max(0, Q^to - Q)", ddpg + w * torch.relu(q_to - q_sup).mean()),
        ]
    return out


def _check_critic(fn: Callable, name: str, reference: Callable, printed: bool, seed: int) -> None:
    for s in (seed, seed + 1):
        args = _critic_batch(s)
        got = _call(fn, name, *args)
        _diagnose(
            name,
            got,
            reference(*args),
            _critic_mistakes(args, printed),
            "differs from the reference loss on a random batch",
            rtol=1e-5,
            atol=1e-7,
        )


def check_critic_loss_printed(fn: Callable, seed: int = 0) -> str:
    """``fn(q_dd, y, q_sup, q_to, w_to)``: eq. (15) as printed, targets on both sides of the critic."""
    _check_critic(fn, "critic_loss_printed", ref.critic_loss_printed, True, seed)
    return _done("eq. (15) as printed: mean (y - Q)^2 + w_to mean (Q(s_i, a_i) - Q^to_i)^2")


def check_critic_loss_lower_bound(fn: Callable, seed: int = 0) -> str:
    """``fn(q_dd, y, q_sup, q_to, w_to)``: gddpg's lower-bound variant, against
    :func:`gddpg.guided.critic_supervision_loss` too."""
    from gddpg.guided import critic_supervision_loss

    _check_critic(fn, "critic_loss_lower_bound", ref.critic_loss_lower_bound, False, seed)
    q_dd, y, q_sup, q_to, w = _critic_batch(seed + 2)
    package = ((y - q_dd) ** 2).mean() + w * critic_supervision_loss(q_sup, q_to, "lower_bound")
    _diagnose(
        "critic_loss_lower_bound",
        fn(q_dd, y, q_sup, q_to, w),
        package,
        [],
        "differs from gddpg.guided's critic loss (DDPG term + w_to critic_supervision_loss)",
        rtol=1e-5,
        atol=1e-7,
    )
    return _done("mean (y - Q)^2 + w_to mean max(0, Q^to - Q)^2, as gddpg.guided computes it")


def check_guided_actor_loss(fn: Callable, seed: int = 0) -> str:
    """``fn(q_pi, u_sup, a_sup, w_to)``: eq. (16) as a loss, sign corrected."""
    from gddpg.guided import actor_supervision_loss

    for s in (seed, seed + 1):
        g = torch.Generator().manual_seed(s)
        q_pi = torch.randn(48, generator=g) - 1.0
        u_sup, a_sup = torch.rand(32, 6, generator=g) * 2 - 1, torch.rand(32, 6, generator=g) * 2 - 1
        w = 0.3 + 0.5 * float(torch.rand(1, generator=g))
        got = _call(fn, "guided_actor_loss", q_pi, u_sup, a_sup, w)
        bc = actor_supervision_loss(u_sup, a_sup)
        _diagnose(
            "guided_actor_loss",
            got,
            -q_pi.mean() + w * bc,
            [
                (
                    "it keeps the paper's printed sign: + w_to ||u - a||^2 inside the argmax pushes the actor *away* "
                    "from a_i; as a loss to minimize it is + w_to (1/N_to) sum ||u(s_i) - a_i||^2",
                    -q_pi.mean() - w * bc,
                ),
                (
                    "its Q term has the wrong sign: the actor ascends Q, so the loss starts with -mean Q(s_j, u(s_j))",
                    q_pi.mean() + w * bc,
                ),
                (
                    "it averages over the action dimensions: ||u - a||^2 sums the squares over the 6 joints, then "
                    "averages over the samples",
                    -q_pi.mean() + w * ((u_sup - a_sup) ** 2).mean(),
                ),
                (
                    "it misses the square: ||u - a||^2, not ||u - a||",
                    -q_pi.mean() + w * (u_sup - a_sup).norm(dim=1).mean(),
                ),
                ("it misses the weight w_to on the behaviour-cloning term", -q_pi.mean() + bc),
            ],
            "differs from -mean Q(s_j, u(s_j)) + w_to (1/N_to) sum_i ||u(s_i) - a_i||^2",
            rtol=1e-5,
            atol=1e-7,
        )
    return _done("eq. (16), sign corrected: -mean Q + w_to mean ||u - a||^2")


# ----- 04 ---------------------------------------------------------------------------
def synthetic_log(seed: int = 0) -> list[dict]:
    """A progress.csv-like log of a guided run: supervisor phases interleaved with actor rollouts."""
    rng = np.random.default_rng(seed)
    rows, n = [], 0
    for epoch in range(4):
        for phase in ["trajopt0", "trajopt1", "final"] + ["ddpg"] * int(rng.integers(2, 6)):
            rows.append({"rollout": n, "epoch": epoch, "phase": phase})
            n += 1
    return rows


def check_w_to_from_log(
    fn: Callable,
    rows: list[dict] | None = None,
    c: float | None = None,
    logged: list[float] | None = None,
    seed: int = 0,
) -> str:
    """``fn(rows, c) -> list``: on a synthetic log (random c), and on ``rows`` with the ``logged`` weights when
    given."""
    rng = np.random.default_rng(seed)
    syn, c_syn = synthetic_log(seed), float(rng.uniform(2, 20))
    got = _call(fn, "w_to_from_log", syn, c_syn)
    actor = [r for r in syn if r["phase"] == "ddpg"]
    n_all = [i for i, r in enumerate(syn) if r["phase"] == "ddpg"]
    _diagnose(
        "w_to_from_log",
        list(map(float, got)) if isinstance(got, (list, tuple, np.ndarray)) else got,
        ref.w_to_from_log(syn, c_syn),
        [
            (
                "it counts the supervisor's rollouts in N_roll: only earlier actor rollouts (phase 'ddpg') advance it",
                [c_syn / (c_syn + i) for i in n_all],
            ),
            (
                "it counts the current rollout in N_roll: the first actor rollout has N_roll = 0 (w_to = 1)",
                [c_syn / (c_syn + k + 1) for k in range(len(actor))],
            ),
            (
                "it returns a weight for every row: one per actor rollout (phase 'ddpg') only",
                [c_syn / (c_syn + i) for i in range(len(syn))],
            ),
        ],
        "differs from c / (c + N_roll), N_roll the actor rollouts before this one",
    )
    extra = ""
    if rows is not None:
        mine = fn(rows, c)
        if logged is not None and not (len(mine) == len(logged) > 0 and np.allclose(mine, logged)):
            raise ExerciseWrong(
                "w_to_from_log: disagrees with the logged w_to column of the run (first values "
                f"{list(np.round(mine[:4], 4))} against {list(np.round(logged[:4], 4))})"
            )
        extra = f", and on the run's {len(mine)} actor rollouts (w_to {mine[0]:.3f} to {mine[-1]:.3g})"
    return _done(f"w_to per actor rollout on a synthetic log (c = {c_syn:.2f}){extra}")


# ----- 05 ---------------------------------------------------------------------------
def check_median_over_seeds(fn: Callable, cases: list[tuple[list, list]] | None = None, seed: int = 0) -> str:
    """``fn(values, ran) -> (median, is_lower_bound)`` against :class:`gddpg.experiments.analysis.Spread`, hand-made and
    random cases."""
    from gddpg.experiments.analysis import Spread

    rng = np.random.default_rng(seed)
    fixed = [
        ([100, None, 300], [600] * 3),
        ([None, None, 200], [600] * 3),
        ([100, None], [600] * 2),
        ([100, 200, None, None], [600] * 4),
        ([40, 80, 20, 60], [600] * 4),
        ([None], [8]),
        ([300, 400, None], [600, 600, 200]),
    ]
    rand = []
    for _ in range(30):
        k = int(rng.integers(1, 6))
        ran = [int(x) for x in rng.choice([200, 600], k)]
        values = [None if rng.random() < 0.4 else int(rng.integers(20, r)) for r in ran]
        rand.append((values, ran))
    all_cases = fixed + rand + list(cases or [])

    def spread(values, ran):
        s = Spread(values, [r if v is None else v for v, r in zip(values, ran)])
        return [float(s.median), float(s.median_beyond)]

    got = []
    for values, ran in all_cases:
        out = _call(fn, "median_over_seeds", values, ran)
        got.append(
            [float(out[0]), float(bool(out[1]))]
            if isinstance(out, (tuple, list)) and len(out) == 2
            else [math.nan, math.nan]
        )
    expected = [spread(v, r) for v, r in all_cases]

    def dropped(values, ran):
        kept = [v for v in values if v is not None]
        return [float(statistics.median(kept)) if kept else math.nan, 0.0]

    _diagnose(
        "median_over_seeds",
        got,
        expected,
        [
            (
                "it drops the unreached seeds: count each at the rollouts it ran (its lower bound), never leave it out",
                [dropped(v, r) for v, r in all_cases],
            ),
            (
                "it never reports a lower bound: where the median depends on an unreached seed it is only a lower "
                "bound (compare with the median with those seeds at infinity)",
                [[e[0], 0.0] for e in expected],
            ),
            (
                "it calls every median with an unreached seed a lower bound: it is exact where the median is the same "
                "with those seeds at infinity",
                [[e[0], float(any(v is None for v in vals))] for e, (vals, _) in zip(expected, all_cases)],
            ),
            (
                "it counts unreached seeds at the budget of the others: a run stopped early only bounds its own value, "
                "at the rollouts it ran",
                [spread(v, [max(r)] * len(r)) for v, r in all_cases],
            ),
        ],
        "differs from summarize's Spread (median with unreached seeds at the rollouts they ran, lower bound where it "
        "depends on them)",
        atol=0,
    )
    return _done(
        f"{len(all_cases)} cases agree with Spread, e.g. [300, 400, None] having run [600, 600, 200] -> "
        f"{tuple(fn([300, 400, None], [600, 600, 200]))}"
    )


# ----- 06 ---------------------------------------------------------------------------
def check_offset_zero_row(
    fn: Callable, agent: Any, scaling: Any, info: dict, episodes: int, table_row: Any = None
) -> str:
    """``fn(agent, scaling, info, episodes) -> (success_rate, mean_depth_mm)``: the adaptability table's offset-0 row,
    exactly."""
    try:
        got = fn(agent, scaling, info, episodes)
    except NotImplementedError as e:
        raise unfinished("offset_zero_row", str(e)) from None
    except ValueError as e:
        if "action" in str(e) and "shape" in str(e):
            raise ExerciseWrong(
                f"offset_zero_row: the env rejected the policy's action ({e}): build it with the checkpoint's options, "
                f"gddpg.make_env(info['task'], **{{**info['env_options'], 'hole_offset': 0.0}}) (it was trained with "
                f"{info['env_options']})"
            ) from None
        raise
    expected = ref.offset_zero_row(agent, scaling, info, episodes)
    if not (isinstance(got, (tuple, list)) and len(got) == 2):
        raise ExerciseWrong("offset_zero_row: return (success_rate, mean_depth_mm)")
    success, depth = float(got[0]), float(got[1])
    if success == expected[0] and abs(depth - expected[1]) <= 1e-9 * max(1.0, abs(expected[1])):
        if table_row is not None and not (
            table_row.success_rate == expected[0] and abs(table_row.mean_depth_mm - expected[1]) <= 1e-6
        ):
            raise ExerciseWrong(
                f"offset_zero_row: right, but the table row differs ({table_row.success_rate}, "
                f"{table_row.mean_depth_mm}): was it computed with seed 0?"
            )
        return _done(f"success rate {success:.3f}, mean depth {depth:.6f} mm, as the table's offset-0 row")
    if abs(depth - 1e3 * expected[1]) < 1e-6 or abs(depth - 1e-3 * expected[1]) < 1e-9:
        raise ExerciseWrong(
            "offset_zero_row: the depth is in the wrong unit: info['insertion_depth'] is in metres, the row is in mm"
        )
    raise ExerciseWrong(
        f"offset_zero_row: ({success:.3f}, {depth:.6f} mm) differs from the table's ({expected[0]:.3f}, "
        f"{expected[1]:.6f} mm): "
        "the episodes must be evaluate_policy's with seed 0 (the table's), on the checkpoint's env options with "
        "hole_offset 0"
    )


# ----- 07 ---------------------------------------------------------------------------
def check_safe_success(fn: Callable, seed: int = 0) -> str:
    """``fn(finals, limit) -> float`` on random episode endings (seated or not, peak forces around the limit)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(20):
        n = int(rng.integers(1, 12))
        limit = float(rng.choice([150.0, 80.0]))
        finals = [
            {"success": bool(rng.random() < 0.6), "peak_force": float(limit * rng.uniform(0.2, 3.0))} for _ in range(n)
        ]
        finals[0]["peak_force"] = limit  # exactly at the limit: a stop at 150 N means 150 N is already too much
        cases.append((finals, limit))
    got = [float(_call(fn, "safe_success", f, lim)) for f, lim in cases]

    def each(
        score: Callable[[dict, float], bool], over: Callable[[list[dict]], list[dict]] = lambda f: f
    ) -> list[float]:
        return [sum(score(x, lim) for x in over(f)) / max(1, len(over(f))) for f, lim in cases]

    _diagnose(
        "safe_success",
        got,
        [ref.safe_success(f, lim) for f, lim in cases],
        [
            (
                "it counts every seated episode: the project asks for seated *and* a peak force under the limit",
                each(lambda x, lim: x["success"]),
            ),
            (
                "it counts every gentle episode: an episode under the force limit that did not seat is no success",
                each(lambda x, lim: x["peak_force"] < lim),
            ),
            (
                "it lets an episode at exactly the limit pass: the force must stay below it",
                each(lambda x, lim: x["success"] and x["peak_force"] <= lim),
            ),
            (
                "it divides by the seated episodes only: the score is a fraction of all the episodes",
                each(lambda x, lim: x["peak_force"] < lim, lambda f: [x for x in f if x["success"]]),
            ),
            (
                "it returns a count: return the fraction of the episodes",
                [sum(bool(x["success"]) and x["peak_force"] < lim for x in f) for f, lim in cases],
            ),
        ],
        "differs from the fraction of episodes seated under the limit",
        where=lambda i: f"{len(cases[i][0])} episodes, limit {cases[i][1]:g} N",
    )
    return _done(f"the fraction seated under the force limit on {len(cases)} random sets of episodes")
