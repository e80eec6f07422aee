"""The guided-DDPG agent: DDPG's update (eqs. 2-5) plus the two supervision terms of eqs. (15)-(16).

:meth:`GuidedDDPG.update` is :meth:`gddpg.rl.ddpg.DDPG.update` written out
again with the two terms added (marked ``# + eq. (15)`` and ``# + eq. (16)``),
so the two read side by side; with ``w_to = 0`` or no supervision batch it
is exactly DDPG's update.
"""

from __future__ import annotations

import torch

from gddpg.guided.config import GuidedDDPGConfig
from gddpg.guided.losses import actor_supervision_loss, critic_supervision_loss
from gddpg.rl.buffer import Batch
from gddpg.rl.config import return_upper_bound
from gddpg.rl.ddpg import DDPG, actor_ascent_loss, critic_regression_loss, critic_target
from gddpg.rl.networks import soft_update_

Supervision = tuple[torch.Tensor, torch.Tensor, torch.Tensor]  # N_to samples (s_i, a_i, Q_i^to) from R_1


class GuidedDDPG(DDPG):
    """DDPG whose critic and actor are also pulled toward the semi-supervisor (eqs. 15-16).

    Eq. (15): min_phi (1/N_dd) sum_j (y_j - Q_phi(s_j, a_j))^2 + w_to (1/N_to) sum_i (Q_phi(s_i, a_i) - Q_i^to)^2;
    by default only where Q_phi < Q_i^to (``critic_target="lower_bound"``, see
    :func:`gddpg.guided.losses.critic_supervision_loss`; the variant "critic-regression" is the equation as printed).

    Eq. (16), sign corrected:
    max_theta (1/N_dd) sum_j Q(s_j, u_theta(s_j)) - w_to (1/N_to) sum_i ||u_theta(s_i) - a_i||^2
    (see :func:`gddpg.guided.losses.actor_supervision_loss`).

    Args: as :class:`gddpg.rl.ddpg.DDPG`, with a :class:`GuidedDDPGConfig`.
    """

    name = "guided-ddpg"
    config_cls = GuidedDDPGConfig
    loss_names = (*DDPG.loss_names, "critic_supervision", "actor_supervision")

    def __init__(self, obs_dim: int, act_dim: int, config: GuidedDDPGConfig | None = None, seed: int = 0):
        super().__init__(obs_dim, act_dim, GuidedDDPGConfig() if config is None else config, seed)

    def update(
        self, batch: Batch, supervision: Supervision | None = None, w_to: float = 0.0
    ) -> dict[str, torch.Tensor]:
        """Alg. 1 lines 19-21: critic by eq. (15), actor by eq. (16), targets by eq. (5).

        Args:
            batch: N_dd transitions from R_2.
            supervision: N_to samples (s_i, a_i, Q_i^to) from R_1, or None.
            w_to: the supervision weight of this rollout.

        Returns DDPG's losses, plus ``critic_supervision`` and ``actor_supervision`` (the unweighted terms) when they
        were applied.
        """
        c, w_to = self.config, float(w_to)
        guided = supervision is not None and w_to > 0
        out: dict[str, torch.Tensor] = {}
        with torch.no_grad():  # eq. (2): y_j from the target networks
            next_q = self.critic_target(batch.next_obs, self.actor_target(batch.next_obs))
            y = critic_target(batch.rew, batch.done, next_q, c.gamma, return_upper_bound(c))
        critic_loss = critic_regression_loss(self.critic(batch.obs, batch.act), y)
        if guided and c.critic_guidance:  # + eq. (15): w_to (1/N_to) sum_i (Q_phi(s_i, a_i) - Q_i^to)^2
            obs, act, q_to = supervision
            out["critic_supervision"] = term = critic_supervision_loss(self.critic(obs, act), q_to, c.critic_target)
            critic_loss = critic_loss + w_to * term
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        q = self.critic_target if c.actor_uses_target_critic else self.critic
        actor_loss = actor_ascent_loss(
            q(batch.obs, self.actor(batch.obs))
        )  # eqs. (3)-(4): gradient through Q only into θ
        if guided and c.actor_guidance:  # + eq. (16): w_to (1/N_to) sum_i ||u_theta(s_i) - a_i||^2
            obs, act, _ = supervision
            scale = 1.0 / self.actor.bound if c.actor_guidance_units == "range" else 1.0  # a / b: the actor's own units
            out["actor_supervision"] = term = actor_supervision_loss(self.actor(obs) * scale, act * scale)
            actor_loss = actor_loss + w_to * term
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=self._actor_params)
        self.actor_opt.step()

        soft_update_(self._targets, self._online, c.tau)  # eq. (5)
        self.updates += 1
        return {
            "critic_loss": critic_loss.detach(),
            "actor_loss": actor_loss.detach(),
            "q_target": y.mean(),
            **{k: v.detach() for k, v in out.items()},
        }


__all__ = ["GuidedDDPG", "Supervision"]
