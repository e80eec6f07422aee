"""MLP builders for actors and critics (shared by DDPG, TD3, SAC and the agents built on them).

All networks work on *normalized* observations and actions: the policy's
output lies in [-1, 1]^m and :class:`gddpg.rl.scaling.Scaling` maps it to the
env's action bounds.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SAC's clamp of log σ (Haarnoja et al. 2018 reference code)


class MLP(nn.Sequential):
    """An ``nn.Sequential`` whose forward calls its Linear and ReLU layers' kernels directly.

    At DDPG's batch of 64, ``Module.__call__`` around each layer (hook checks,
    then ``forward``, then ``F.relu``'s own Python) costs about half of a
    small network's forward pass (41 against 20 µs for a 4-3 network, CPU). The operations are the same (``F.linear``,
    ``torch.relu``), so the results are bit-identical; hooks registered on
    the layers themselves are not run (hooks on the MLP are). Other layer
    types are called as usual.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for m in self._modules.values():
            kind = type(m)
            if kind is nn.Linear:
                x = F.linear(x, m.weight, m.bias)
            elif kind is nn.ReLU and not m.inplace:
                x = torch.relu(x)
            else:
                x = m(x)
        return x


def mlp(sizes: list[int], activation: type[nn.Module] = nn.ReLU, final_init: float | None = None) -> MLP:
    """Linear layers of widths ``sizes`` with ``activation`` between them (none after the last).

    Args:
        sizes: [input, hidden..., output] widths.
        activation: module class placed after every layer but the last.
        final_init: if given, the last layer's weights and biases are drawn
            uniformly from [-final_init, final_init] (DDPG, Lillicrap et al. 2016, use 3e-3).
    """
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(activation())
    if final_init is not None:
        nn.init.uniform_(layers[-1].weight, -final_init, final_init)
        nn.init.uniform_(layers[-1].bias, -final_init, final_init)
    return MLP(*layers)


class DeterministicActor(nn.Module):
    """u_θ(s) = b ⊙ tanh(MLP(s)) in [-b, b] ⊆ [-1, 1]^act_dim (DDPG's and TD3's policy).

    Args:
        obs_dim: observation size.
        act_dim: action size.
        hidden_sizes: hidden layer widths.
        final_init: uniform init range of the last layer (see :func:`mlp`).
        bound: b, the actor's range in every action dimension as a fraction of
            the env's bounds (1: all of it, the usual tanh actor). The buffer
            ``bound`` holds it per dimension, so checkpoints and exported
            policies carry it; guided-DDPG may set it from the supervisor's
            actions (``supervisor_action_bound``).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden_sizes: tuple[int, ...],
        final_init: float | None = None,
        bound: float = 1.0,
    ):
        super().__init__()
        self.net = mlp([obs_dim, *hidden_sizes, act_dim], final_init=final_init)
        self.register_buffer("bound", torch.full((act_dim,), float(bound)))
        self._full_range = bool(bound == 1.0)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        a = torch.tanh(self.net(obs))
        return (
            a if self._full_range else a * self.bound
        )  # times 1.0 would be exact: skipping it only saves the operation

    def set_bound(self, bound: torch.Tensor) -> None:
        """Set b (per action dimension); write the buffer through here, so forward knows whether b = 1."""
        self.bound.copy_(bound)
        self._full_range = bool((self.bound == 1.0).all())

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
        _ones_if_missing(state_dict, prefix + "bound", self.bound)  # saved before the bound existed: the full range
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
        self._full_range = bool((self.bound == 1.0).all())


def _ones_if_missing(state_dict: dict, key: str, like: torch.Tensor) -> None:
    """Fill a buffer that checkpoints from before it existed lack with ones (its neutral value)."""
    if key not in state_dict:
        state_dict[key] = torch.ones_like(like)


class QCritic(nn.Module):
    """Q_φ(s, a) = MLP([s, a / c]), returned with shape (batch,).

    Args:
        obs_dim: observation size.
        act_dim: action size.
        hidden_sizes: hidden layer widths.
        final_init: uniform init range of the last layer (see :func:`mlp`).

    The buffer ``action_scale`` c (ones unless set) divides the action input:
    an actor bounded to [-b, b] sets c = b (``normalize_critic_action``), so
    the critic sees its actions on [-1, 1] whatever b.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...], final_init: float | None = None):
        super().__init__()
        self.net = mlp([obs_dim + act_dim, *hidden_sizes, 1], final_init=final_init)
        self.register_buffer("action_scale", torch.ones(act_dim))
        self._unscaled = True

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        a = (
            act if self._unscaled else act / self.action_scale
        )  # x / 1.0 would be exact: skipping it only saves the operation
        return self.net(torch.cat([obs, a], dim=-1)).squeeze(-1)

    def set_action_scale(self, scale: torch.Tensor) -> None:
        """Set c (per action dimension); write the buffer through here, so forward knows whether c = 1."""
        self.action_scale.copy_(scale)
        self._unscaled = bool((self.action_scale == 1.0).all())

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
        _ones_if_missing(state_dict, prefix + "action_scale", self.action_scale)
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
        self._unscaled = bool((self.action_scale == 1.0).all())


class TwinQCritic(nn.Module):
    """Two independent critics (Q_φ1, Q_φ2) for clipped double-Q learning (TD3, SAC)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]):
        super().__init__()
        self.q1 = QCritic(obs_dim, act_dim, hidden_sizes)
        self.q2 = QCritic(obs_dim, act_dim, hidden_sizes)

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.q1(obs, act), self.q2(obs, act)


class SquashedGaussianActor(nn.Module):
    """SAC's policy: a = tanh(μ(s) + σ(s) ε), ε ~ N(0, I), with its log-density.

    Args:
        obs_dim: observation size.
        act_dim: action size.
        hidden_sizes: hidden layer widths of the shared trunk.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]):
        super().__init__()
        self.trunk = mlp([obs_dim, *hidden_sizes])
        self.trunk.append(nn.ReLU())
        self.mu = nn.Linear(hidden_sizes[-1], act_dim)
        self.log_std = nn.Linear(hidden_sizes[-1], act_dim)

    def forward(
        self, obs: torch.Tensor, deterministic: bool = False, with_logprob: bool = True
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Returns (action in [-1, 1], log π(a|s) of shape (batch,) or None)."""
        h = self.trunk(obs)
        mu = self.mu(h)
        if deterministic:
            return torch.tanh(mu), None
        log_std = self.log_std(h).clamp(LOG_STD_MIN, LOG_STD_MAX)
        std = log_std.exp()
        eps = torch.randn_like(mu)
        pre = mu + std * eps
        act = torch.tanh(pre)
        if not with_logprob:
            return act, None
        # log N(pre; mu, std) minus log|d tanh/d pre| = log(1 - tanh^2) = 2 (log 2 - x - softplus(-2x)), a stable form.
        logp = (-0.5 * eps.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        logp = logp - (2.0 * (math.log(2.0) - pre - nn.functional.softplus(-2.0 * pre))).sum(-1)
        return act, logp


def soft_update_(target: list[torch.Tensor], source: list[torch.Tensor], tau: float) -> None:
    """Eq. (5): target ← δ source + (1 - δ) target, in place, for parameter lists (one fused foreach call)."""
    with torch.no_grad():
        torch._foreach_lerp_(target, source, tau)


def hard_update_(target: nn.Module, source: nn.Module) -> None:
    """Copy ``source``'s parameters into ``target`` (initialization of target nets, Alg. 1 line 2)."""
    target.load_state_dict(source.state_dict())


def freeze(module: nn.Module) -> nn.Module:
    """Mark every parameter of ``module`` as not requiring grad (target networks); returns it."""
    for p in module.parameters():
        p.requires_grad_(False)
    return module
