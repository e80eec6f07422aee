"""DDPG as in the paper's Section II-A, eqs. (2)-(5) (Lillicrap et al. 2016).

The loss pieces are small functions of tensors, shared with TD3 and with
algorithms built on DDPG's update.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from gddpg.rl.base import Agent, make_adam
from gddpg.rl.buffer import Batch
from gddpg.rl.config import RETURN_BOUND_FROM_ENV, AgentConfig, check_return_upper_bound, return_upper_bound
from gddpg.rl.networks import DeterministicActor, QCritic, freeze, soft_update_
from gddpg.rl.noise import NOISE_KINDS, make_noise
from gddpg.validation import check_choice, check_fractions, check_number


@dataclass
class DeterministicActorCriticConfig(AgentConfig):
    """What DDPG and TD3 share beyond :class:`AgentConfig`: networks and exploration of a deterministic actor.

    Defaults are Lillicrap et al. (2016)'s DDPG, except the target clip.

    Args:
        hidden_sizes: actor and critic hidden widths (Lillicrap et al.: 400, 300).
        actor_lr: α of eq. (4) (Lillicrap et al.: 1e-4).
        critic_lr: critic Adam learning rate (Lillicrap et al.: 1e-3).
        noise: exploration noise, "ou" (Lillicrap et al.), "gaussian" or "none".
        noise_sigma: its σ in normalized action units (OU: 0.2, Lillicrap et al.).
        ou_theta: OU mean reversion θ (Lillicrap et al.: 0.15).
        final_init: uniform init range of the actor's output layer (Lillicrap et al.: 3e-3;
            0: PyTorch's default init).
        return_upper_bound: the largest return any policy can get: a number,
            None (unknown: no clip) or "env" (default: the env's own
            ``return_upper_bound``, which the trainer fills in; 0 for the
            assembly tasks, whose rewards are -cost <= 0; None for envs that
            declare none). Eq. (2)'s y_j is clipped at it: no Q-value can
            exceed it, so a bootstrapped target above it is the critic's
            overestimation feeding itself (the max bias of Thrun & Schwartz, 1993).
    """

    hidden_sizes: tuple[int, ...] = (400, 300)
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    noise: str = "ou"
    noise_sigma: float = 0.2
    ou_theta: float = 0.15
    final_init: float = 3e-3
    return_upper_bound: float | str | None = RETURN_BOUND_FROM_ENV

    def validate(self) -> None:
        super().validate()
        check_return_upper_bound(self.return_upper_bound)
        check_choice("noise", self.noise, NOISE_KINDS)
        check_number("noise_sigma", self.noise_sigma, 0.0, 10.0)
        check_number("ou_theta", self.ou_theta, 0.0, 100.0)
        check_number("final_init", self.final_init, 0.0, 10.0)


@dataclass
class DDPGConfig(DeterministicActorCriticConfig):
    """DDPG hyperparameters. Paper's list (Sec. IV-A) where it gives one, else Lillicrap et al. (2016).

    The fields it declares or whose default it changes; the others are
    :class:`DeterministicActorCriticConfig`'s (Lillicrap et al.) and :class:`AgentConfig`'s
    (γ 0.99, |R_2| = 1e6 as the paper's Sec. IV-A, 1000 uniform random steps first, one update per step as Alg. 1).

    Args:
        tau: soft target update rate δ of eq. (5). The paper's Sec. IV-A sets it
            to 0.001 and calls it γ there; Sec. II-A suggests δ ≈ 0.01. We take 0.001.
        batch_size: N_dd = 64 (paper, Sec. IV-A).
        actor_uses_target_critic: eq. (3) as printed ascends the *target*
            critic Q_φ̂; eq. (4) and Lillicrap et al. use the online critic
            Q_φ (default False).
        action_bound: the actor's range, a fraction in (0, 1] of the env's
            action bounds: u_θ(s) and its exploration lie in [-b, b]
            (:class:`gddpg.rl.networks.DeterministicActor`; default 1, the
            whole range, as Lillicrap et al.).
        normalize_critic_action: the critic sees a / b, the actor's range
            mapped to [-1, 1] (default False: a as the env takes it). Without it
            a narrow b hands the critic actions of a few hundredths, which its
            first layer, initialized for inputs of order 1, barely weighs.
    """

    tau: float = 0.001
    batch_size: int = 64
    actor_uses_target_critic: bool = False
    action_bound: float = 1.0
    normalize_critic_action: bool = False

    def validate(self) -> None:
        super().validate()
        check_number("action_bound", self.action_bound, 0.0, 1.0, lo_open=True)


# ----- the loss pieces, eqs. (2)-(3) ------------------------------------------------
def critic_target(
    rew: torch.Tensor, done: torch.Tensor, next_q: torch.Tensor, gamma: float, upper: float | None = None
) -> torch.Tensor:
    """Eq. (2): y_j = r_j + γ (1 - done_j) Q_φ̂(s_{j+1}, u_θ̂(s_{j+1})); done_j = 1 only on termination.

    Args:
        rew: rewards r_j, shape (N,).
        done: 1.0 where s_{j+1} is terminal, 0.0 otherwise (time-limit truncation included).
        next_q: target critic value at the next state and target action, shape (N,).
        gamma: discount γ.
        upper: clip y_j at this known upper bound of every return (None: no clip).
    """
    y = rew + gamma * (1.0 - done) * next_q
    return y if upper is None else y.clamp(max=upper)


def critic_regression_loss(q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Eq. (2): (1/N) Σ_j (y_j - Q_φ(s_j, a_j))²."""
    return F.mse_loss(q, y)


def actor_ascent_loss(q_pi: torch.Tensor) -> torch.Tensor:
    """Eq. (3) as a loss to minimize: -(1/N) Σ_j Q(s_j, u_θ(s_j)); its gradient is eq. (4)."""
    return -q_pi.mean()


class DeterministicActorCritic(Agent):
    """What DDPG and TD3 share: a tanh actor u_θ, a critic, their target copies, Adam, exploration noise.

    Subclasses call :meth:`_build` from ``__init__`` with a factory of their critic
    (called after the actor is built, so both draw their initial weights in that order);
    the rest comes from their :class:`DeterministicActorCriticConfig`.
    """

    def _build(self, make_critic: Callable[[], torch.nn.Module]) -> None:
        """Actor (over the whole range), critic, target copies, optimizers and noise from ``self.config``.

        Args:
            make_critic: builds the critic (a :class:`~gddpg.rl.networks.QCritic` or a
                :class:`~gddpg.rl.networks.TwinQCritic`).
        """
        c, obs_dim, act_dim = self.config, self.obs_dim, self.act_dim
        self.actor = DeterministicActor(obs_dim, act_dim, c.hidden_sizes, c.final_init or None)
        self.critic = make_critic()
        self.actor_target = freeze(copy.deepcopy(self.actor))  # Alg. 1 line 2: θ̂ ← θ, φ̂ ← φ
        self.critic_target = freeze(copy.deepcopy(self.critic))
        self.actor_opt = make_adam(self.actor.parameters(), c.actor_lr)
        self.critic_opt = make_adam(self.critic.parameters(), c.critic_lr)
        self.nets = {
            "actor": self.actor,
            "critic": self.critic,
            "actor_target": self.actor_target,
            "critic_target": self.critic_target,
        }
        self.optimizers = {"actor": self.actor_opt, "critic": self.critic_opt}
        self.noise = make_noise(c.noise, act_dim, c.noise_sigma, self.seed, theta=c.ou_theta)
        self._critics_scaled = False  # DDPG's normalize_critic_action turns it on
        self._actor_params = list(self.actor.parameters())
        self._online = self._actor_params + list(self.critic.parameters())
        self._targets = list(self.actor_target.parameters()) + list(self.critic_target.parameters())

    def reset(self) -> None:
        if self.noise is not None:
            self.noise.reset()

    @torch.inference_mode()  # acting builds no graph; cheaper than no_grad
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """u_θ(s) + N_ex(t), clipped to the actor's range [-b, b] (Alg. 1 line 16); u_θ(s) if ``deterministic``."""
        a = self.actor(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0].numpy().astype(np.float64)
        if not deterministic and self.noise is not None:
            bound = self.action_range()
            a = np.clip(a + self.noise(), -bound, bound)
        return a

    def action_range(self) -> np.ndarray:
        return self.actor.bound.numpy().astype(np.float64)

    def set_action_bound(self, bound: np.ndarray | float) -> None:
        """Set the actor's range b (per action dimension, fractions of the env's bounds) in u_θ and its target copy."""
        b = torch.as_tensor(check_fractions("action bound", bound, tuple(self.actor.bound.shape)), dtype=torch.float32)
        for actor in (self.actor, self.actor_target):
            actor.set_bound(b)
        if self._critics_scaled:
            for critic in (self.critic, self.critic_target):
                for q in critic.modules():
                    if isinstance(q, QCritic):
                        q.set_action_scale(b)

    def noise_state(self) -> Any:
        return None if self.noise is None else self.noise.state_dict()

    def load_noise_state(self, state: Any) -> None:
        if self.noise is not None:
            self.noise.load_state_dict(state)


class DDPG(DeterministicActorCritic):
    """Deep deterministic policy gradient, eqs. (2)-(5).

    Args:
        obs_dim: observation size.
        act_dim: action size.
        config: a :class:`DDPGConfig`.
        seed: seed of the exploration noise (networks draw from torch's global generator).
    """

    name = "ddpg"
    config_cls = DDPGConfig
    loss_names = ("critic_loss", "actor_loss", "q_target")

    def __init__(self, obs_dim: int, act_dim: int, config: DDPGConfig | None = None, seed: int = 0):
        config = DDPGConfig() if config is None else config
        super().__init__(obs_dim, act_dim, config, seed)
        c = self.config
        self._build(lambda: QCritic(obs_dim, act_dim, c.hidden_sizes, c.final_init or None))
        self._critics_scaled = c.normalize_critic_action
        if c.action_bound < 1:
            self.set_action_bound(c.action_bound)  # the critics' action scale too, with normalize_critic_action

    def critic_loss(self, batch: Batch, y: torch.Tensor) -> torch.Tensor:
        """Eq. (2)'s regression of Q_φ(s_j, a_j) onto the fixed target y_j."""
        return critic_regression_loss(self.critic(batch.obs, batch.act), y)

    def actor_loss(self, batch: Batch) -> torch.Tensor:
        """Eq. (3): ascend Q(s_j, u_θ(s_j)) (online critic unless ``actor_uses_target_critic``)."""
        q = self.critic_target if self.config.actor_uses_target_critic else self.critic
        return actor_ascent_loss(q(batch.obs, self.actor(batch.obs)))

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One DDPG step: critic by eq. (2), actor by eqs. (3)-(4), targets by eq. (5)."""
        c = self.config
        with torch.no_grad():  # eq. (2): y_j from the target networks
            next_q = self.critic_target(batch.next_obs, self.actor_target(batch.next_obs))
            y = critic_target(batch.rew, batch.done, next_q, c.gamma, return_upper_bound(c))
        critic_loss = self.critic_loss(batch, y)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        actor_loss = self.actor_loss(batch)  # eqs. (3)-(4): gradient through Q only into θ
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=self._actor_params)
        self.actor_opt.step()

        soft_update_(self._targets, self._online, c.tau)  # eq. (5)
        self.updates += 1
        return {"critic_loss": critic_loss.detach(), "actor_loss": actor_loss.detach(), "q_target": y.mean()}
