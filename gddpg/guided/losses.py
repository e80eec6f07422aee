"""The guided losses of eqs. (15)-(16) as pure functions of tensors, and the supervision weight w_to.

Eq. (15), the critic::

    min_phi (1/N_dd) sum_j (y_j - Q_phi(s_j, a_j))^2 + w_to (1/N_to) sum_i (Q_phi(s_i, a_i) - Q_i^to)^2

Eq. (16), the actor (sign corrected, see :func:`actor_supervision_loss`)::

    max_theta (1/N_dd) sum_j Q(s_j, u_theta(s_j)) - w_to (1/N_to) sum_i ||u_theta(s_i) - a_i||^2

with w_to = c / (c + N_roll) (Sec. III). The first terms are DDPG's
(:func:`gddpg.rl.ddpg.critic_regression_loss`, :func:`gddpg.rl.ddpg.actor_ascent_loss`);
these are the second terms.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

CRITIC_TARGETS = ("lower_bound", "regression")


def supervision_weight(c: float, n_roll: int) -> float:
    """w_to = c / (c + N_roll) (Sec. III); 1 at the first actor rollout, 0 when c = 0."""
    return c / (c + n_roll) if c + n_roll > 0 else 0.0


def critic_supervision_loss(q_sup: torch.Tensor, q_to: torch.Tensor, target: str = "lower_bound") -> torch.Tensor:
    """Eq. (15)'s second term, (1/N_to) sum_i (Q_phi(s_i, a_i) - Q_i^to)^2, or its one-sided form.

    ``target="regression"`` is the term as printed. ``"lower_bound"`` keeps
    only the part where the critic is below Q^to, max(0, Q^to - Q)^2: Q^to is
    what the supervisor's own policy earns after (s_i, a_i), and DDPG's critic
    estimates the optimal Q, which is at least that. A critic bootstrapped
    from an output near 0 with rewards <= 0 approaches its values from above,
    so the regression pulls Q down at the supervisor's actions only, and can
    make the critic rate the actor's own actions above the supervisor's
    (``python -m gddpg bench critic`` measures it; the documentation's Fig. 5
    page has the figures).

    Args:
        q_sup: Q_phi(s_i, a_i) on the supervision batch, (N_to,).
        q_to: the supervisor's values Q_i^to, (N_to,).
        target: one of :data:`CRITIC_TARGETS`.
    """
    if target == "regression":
        return F.mse_loss(q_sup, q_to)
    return (torch.relu(q_to - q_sup) ** 2).mean()


def actor_supervision_loss(u_sup: torch.Tensor, a_sup: torch.Tensor) -> torch.Tensor:
    """Eq. (16)'s second term: (1/N_to) sum_i ||u_theta(s_i) - a_i||^2.

    As printed, eq. (16) reads argmax_theta of Q + w_to ||u - a||^2, which
    would push the actor *away* from the supervisor's actions; the
    supervision must pull it toward them, so the guided actor loss (to
    minimize) is -mean Q + w_to times this term.

    Args:
        u_sup: the actor's actions u_theta(s_i), (N_to, dU).
        a_sup: the supervisor's actions a_i, (N_to, dU).
    """
    return ((u_sup - a_sup) ** 2).sum(dim=1).mean()


__all__ = ["CRITIC_TARGETS", "actor_supervision_loss", "critic_supervision_loss", "supervision_weight"]
