"""SAC (Haarnoja et al. 2018): twin Q, tanh-squashed Gaussian policy, automatic entropy tuning.

Defaults are rlkit's (``rlkit/torch/sac``), which the paper used for its SAC
baseline with the reward scale tuned to 10 (Sec. IV-B.3).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from gddpg.rl.base import Agent, make_adam
from gddpg.rl.buffer import Batch
from gddpg.rl.config import AgentConfig
from gddpg.rl.ddpg import critic_regression_loss, critic_target
from gddpg.rl.networks import SquashedGaussianActor, TwinQCritic, freeze, soft_update_
from gddpg.validation import check_number


@dataclass
class SACConfig(AgentConfig):
    """SAC hyperparameters: :class:`AgentConfig`'s, whose defaults are rlkit's SAC, plus SAC's own.

    Args:
        reward_scale: rewards are multiplied by this in the critic target
            (rlkit default 1; the paper tuned it to 10 for the assembly tasks).
        alpha_lr: Adam learning rate of log α (3e-4).
        init_alpha: initial entropy temperature α (1.0, i.e. log α = 0).
        autotune_alpha: tune α to keep the policy's entropy near ``target_entropy``.
        target_entropy: entropy target; None means -act_dim (Haarnoja et al. 2018).
    """

    reward_scale: float = 1.0
    alpha_lr: float = 3e-4
    init_alpha: float = 1.0
    autotune_alpha: bool = True
    target_entropy: float | None = None

    def validate(self) -> None:
        super().validate()
        check_number("reward_scale", self.reward_scale, 0.0, 1e6, lo_open=True)
        check_number("alpha_lr", self.alpha_lr, 0.0, 1.0, lo_open=True)
        check_number("init_alpha", self.init_alpha, 0.0, 1e6, lo_open=True)
        if self.target_entropy is not None:
            check_number("target_entropy", self.target_entropy, -1e6, 1e6)


class SAC(Agent):
    """Soft actor-critic with automatic entropy tuning.

    Args:
        obs_dim: observation size.
        act_dim: action size.
        config: a :class:`SACConfig`.
        seed: unused (SAC samples with torch's global generator, which the trainer seeds).
    """

    name = "sac"
    config_cls = SACConfig
    loss_names = ("critic_loss", "actor_loss", "alpha_loss", "alpha", "q_target")

    def __init__(self, obs_dim: int, act_dim: int, config: SACConfig | None = None, seed: int = 0):
        config = SACConfig() if config is None else config
        super().__init__(obs_dim, act_dim, config, seed)
        c = self.config
        self.actor = SquashedGaussianActor(obs_dim, act_dim, c.hidden_sizes)
        self.critic = TwinQCritic(obs_dim, act_dim, c.hidden_sizes)
        self.critic_target = freeze(copy.deepcopy(self.critic))
        self.log_alpha = torch.tensor(float(np.log(c.init_alpha)), requires_grad=True)
        self.target_entropy = -float(act_dim) if c.target_entropy is None else float(c.target_entropy)
        self.actor_opt = make_adam(self.actor.parameters(), c.actor_lr)
        self.critic_opt = make_adam(self.critic.parameters(), c.critic_lr)
        self.alpha_opt = make_adam([self.log_alpha], c.alpha_lr)
        self.nets = {"actor": self.actor, "critic": self.critic, "critic_target": self.critic_target}
        self.optimizers = {"actor": self.actor_opt, "critic": self.critic_opt, "alpha": self.alpha_opt}
        self.extra_tensors = {"log_alpha": self.log_alpha}
        self._actor_params = list(self.actor.parameters())
        self._critic_params = list(self.critic.parameters())
        self._targets = list(self.critic_target.parameters())

    @torch.inference_mode()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """A sample of π(·|s), or tanh(μ(s)) if ``deterministic``."""
        a, _ = self.actor(
            torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0), deterministic=deterministic, with_logprob=False
        )
        return a[0].numpy().astype(np.float64)

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """Critics on the soft clipped double-Q target, then policy, then α, then critic targets."""
        c = self.config
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():  # soft target: min Q' - α log π at a fresh next action
            next_act, next_logp = self.actor(batch.next_obs)
            next_q = torch.minimum(*self.critic_target(batch.next_obs, next_act)) - alpha * next_logp
            y = critic_target(c.reward_scale * batch.rew, batch.done, next_q, c.gamma)
        q1, q2 = self.critic(batch.obs, batch.act)
        critic_loss = critic_regression_loss(q1, y) + critic_regression_loss(q2, y)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        act, logp = self.actor(batch.obs)  # policy: minimize E[α log π(a|s) - min Q(s, a)]
        actor_loss = (alpha * logp - torch.minimum(*self.critic(batch.obs, act))).mean()
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=self._actor_params)
        self.actor_opt.step()

        out = {
            "critic_loss": critic_loss.detach(),
            "actor_loss": actor_loss.detach(),
            "alpha": alpha,
            "q_target": y.mean(),
        }
        if c.autotune_alpha:  # temperature: keep E[-log π] near the target entropy
            alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
            self.alpha_opt.zero_grad(set_to_none=True)
            alpha_loss.backward()
            self.alpha_opt.step()
            out["alpha_loss"] = alpha_loss.detach()

        soft_update_(self._targets, self._critic_params, c.tau)
        self.updates += 1
        return out
