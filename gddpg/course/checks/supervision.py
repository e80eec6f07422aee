"""Checks of notebook 03 (guided-DDPG), the supervision terms: the bounded actor's range from R_1 and the losses of
eqs. (15)-(16)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from gddpg.course import solutions as ref
from gddpg.course.checks.compare import _call, _diagnose, _done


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
