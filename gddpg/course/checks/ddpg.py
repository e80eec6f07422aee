"""Checks of notebook 01 (DDPG): the critic target, the actor loss, the soft update, the whole update."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch

from gddpg.course import ExerciseWrong, unfinished
from gddpg.course import solutions as ref
from gddpg.course.checks.compare import _call, _close, _diagnose, _done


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
