"""TD3 (Fujimoto et al. 2018): DDPG plus clipped double Q, target policy smoothing and delayed actor updates.

Defaults are rlkit's (``rlkit/torch/td3``), which the paper used for its TD3 baseline (Sec. IV-B.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gddpg.rl.buffer import Batch
from gddpg.rl.config import return_upper_bound
from gddpg.rl.ddpg import (
    DeterministicActorCritic,
    DeterministicActorCriticConfig,
    actor_ascent_loss,
    critic_regression_loss,
    critic_target,
)
from gddpg.rl.networks import TwinQCritic, soft_update_
from gddpg.validation import check_number


@dataclass
class TD3Config(DeterministicActorCriticConfig):
    """TD3 hyperparameters (rlkit defaults).

    The fields it declares or whose default it changes; the others are
    :class:`~gddpg.rl.ddpg.DeterministicActorCriticConfig`'s (hidden widths 400, 300 and critic
    learning rate 1e-3, as rlkit's TD3; eq. (2)'s target clipped at the env's bound, as DDPG's) and
    :class:`~gddpg.rl.config.AgentConfig`'s (γ 0.99, τ 0.005, batch 256, replay 1e6, 1000 uniform random
    steps first, one update per step: rlkit's TD3 example too).

    Args:
        actor_lr: actor Adam learning rate (1e-3).
        final_init: 0, PyTorch's default init of the actor's output layer (rlkit's TD3).
        policy_delay: actor and target updates every this many critic updates (2).
        target_noise: σ of the target policy smoothing noise (0.2).
        target_noise_clip: that noise is clipped to ±this (0.5).
        noise: exploration noise kind, "gaussian" (rlkit), "ou" or "none".
        noise_sigma: exploration σ in normalized action units (0.1).
    """

    actor_lr: float = 1e-3
    final_init: float = 0.0
    policy_delay: int = 2
    target_noise: float = 0.2
    target_noise_clip: float = 0.5
    noise: str = "gaussian"
    noise_sigma: float = 0.1

    def validate(self) -> None:
        super().validate()
        check_number("policy_delay", self.policy_delay, 1, 1000, integer=True)
        check_number("target_noise", self.target_noise, 0.0, 10.0)
        check_number("target_noise_clip", self.target_noise_clip, 0.0, 10.0)


class TD3(DeterministicActorCritic):
    """Twin delayed DDPG.

    Args:
        obs_dim: observation size.
        act_dim: action size.
        config: a :class:`TD3Config`.
        seed: seed of the exploration noise.
    """

    name = "td3"
    config_cls = TD3Config
    loss_names = ("critic_loss", "actor_loss", "q_target")

    def __init__(self, obs_dim: int, act_dim: int, config: TD3Config | None = None, seed: int = 0):
        config = TD3Config() if config is None else config
        super().__init__(obs_dim, act_dim, config, seed)
        c = self.config
        self._build(lambda: TwinQCritic(obs_dim, act_dim, c.hidden_sizes))

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """Critics on the clipped double-Q target every step; actor and targets every ``policy_delay`` steps."""
        c = self.config
        with torch.no_grad():  # target policy smoothing + clipped double Q
            eps = (torch.randn_like(batch.act) * c.target_noise).clamp(-c.target_noise_clip, c.target_noise_clip)
            next_act = (self.actor_target(batch.next_obs) + eps).clamp(-1.0, 1.0)
            next_q = torch.minimum(*self.critic_target(batch.next_obs, next_act))
            y = critic_target(batch.rew, batch.done, next_q, c.gamma, return_upper_bound(c))
        q1, q2 = self.critic(batch.obs, batch.act)
        critic_loss = critic_regression_loss(q1, y) + critic_regression_loss(q2, y)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        self.updates += 1
        out = {"critic_loss": critic_loss.detach(), "q_target": y.mean()}
        if self.updates % c.policy_delay == 0:  # delayed actor (ascends Q_1) and target updates
            actor_loss = actor_ascent_loss(self.critic.q1(batch.obs, self.actor(batch.obs)))
            self.actor_opt.zero_grad(set_to_none=True)
            actor_loss.backward(inputs=self._actor_params)
            self.actor_opt.step()
            soft_update_(self._targets, self._online, c.tau)
            out["actor_loss"] = actor_loss.detach()
        return out
