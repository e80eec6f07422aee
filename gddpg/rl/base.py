"""What every agent provides, and the Adam step they share.

An agent works in normalized units (see :mod:`gddpg.rl.scaling`); the
trainer owns the env, the replay buffer and the bookkeeping. A new algorithm
subclasses :class:`Agent` (or an existing agent) and sets its ``name``, which
its checkpoints record; this package looks nothing up by name: the table of
every algorithm the commands offer (name -> agent, trainer and config
classes) is :mod:`gddpg.algorithms`, above it.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from gddpg.rl.buffer import Batch
from gddpg.rl.config import AgentConfig


class Agent:
    """Base class of an off-policy actor-critic agent.

    Args:
        obs_dim: observation size.
        act_dim: action size.
        config: the algorithm's config (an instance of ``config_cls``).
        seed: seeds the agent's own generators (exploration noise).

    Subclasses set ``config_cls`` and ``loss_names``, build their networks and
    optimizers in ``__init__`` and list them in ``self.nets`` and
    ``self.optimizers`` (name → object), which is all that checkpoints need;
    other tensors (for example SAC's log α) go in ``self.extra_tensors``.
    """

    name: ClassVar[str] = (
        "agent"  # the algorithm's name: checkpoints record it, gddpg.algorithms lists the agent under it
    )
    config_cls: ClassVar[type[AgentConfig]] = AgentConfig
    loss_names: ClassVar[tuple[str, ...]] = ()

    def __init__(self, obs_dim: int, act_dim: int, config: AgentConfig, seed: int = 0):
        if not isinstance(config, self.config_cls):
            raise ValueError(f"config must be a {self.config_cls.__name__}; got {type(config).__name__}")
        config.validate()
        self.obs_dim, self.act_dim, self.config, self.seed = int(obs_dim), int(act_dim), config, int(seed)
        self.nets: dict[str, nn.Module] = {}
        self.optimizers: dict[str, torch.optim.Optimizer] = {}
        self.extra_tensors: dict[str, torch.Tensor] = {}
        self.updates = 0

    # ----- acting -------------------------------------------------------------
    def reset(self) -> None:
        """Called at the start of every training rollout (restart temporally correlated noise)."""

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Action in [-1, 1]^act_dim for one normalized observation; exploration unless ``deterministic``."""
        raise NotImplementedError

    def action_range(self) -> np.ndarray | float:
        """b: the agent acts in [-b, b] (per dimension), a part of [-1, 1]; the warm-up's uniform actions stay in it
        too."""
        return 1.0

    # ----- learning -----------------------------------------------------------
    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One gradient update on ``batch``; returns detached scalar losses, keys from ``loss_names`` (a key may be
        absent on updates that skip it)."""
        raise NotImplementedError

    # ----- state ----------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "nets": {k: m.state_dict() for k, m in self.nets.items()},
            "optimizers": {k: o.state_dict() for k, o in self.optimizers.items()},
            "extra_tensors": {k: t.detach().clone() for k, t in self.extra_tensors.items()},
            "updates": self.updates,
            "noise": self.noise_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for k, m in self.nets.items():
            m.load_state_dict(state["nets"][k])
        for k, o in self.optimizers.items():
            o.load_state_dict(state["optimizers"][k])
        with torch.no_grad():
            for k, t in self.extra_tensors.items():
                t.copy_(state["extra_tensors"][k])
        self.updates = int(state["updates"])
        self.load_noise_state(state["noise"])

    def noise_state(self) -> Any:
        return None

    def load_noise_state(self, state: Any) -> None:
        pass

    def all_finite(self) -> bool:
        """Whether every parameter and extra tensor is finite (the trainer's NaN/Inf guard)."""
        tensors = [p for m in self.nets.values() for p in m.parameters()] + list(self.extra_tensors.values())
        return bool(all(torch.isfinite(t).all() for t in tensors))


class LeanAdam(torch.optim.Adam):
    """``torch.optim.Adam(fused=True)`` with the same arithmetic and less Python around it.

    At DDPG's sizes one fused kernel does the arithmetic, while
    ``Optimizer.step``'s hooks, profiler scopes and per-step regrouping of the
    tensors cost about as much again; ``zero_grad`` adds about 0.2 ms
    (measured, ``torch.profiler``, torch 2.13 CPU). Step hooks
    (``register_step_pre_hook``) are therefore not run. After the first step
    (which builds the state through Adam's own code) :meth:`step` hands the
    same lists to the same kernel, so results are bit-identical
    (``tests/test_rl_units.py``); ``state_dict`` and ``load_state_dict`` are Adam's.

    The lists are built once and kept (:meth:`_lists`) until
    ``load_state_dict`` or a change in which parameters have gradients. The
    step counts are views of one vector, so one ``add_`` counts the step for
    every tensor: ``torch._foreach_add_`` on 0-d tensors is one add per tensor on CPU.
    Only what DDPG, TD3 and SAC use: one parameter group, no AMSGrad,
    ``maximize`` or gradient scaling.
    """

    def __init__(self, params, lr: float):
        super().__init__(params, lr=lr, fused=True)
        if len(self.param_groups) != 1:
            raise ValueError("LeanAdam takes one parameter group")
        self._kept: tuple | None = None

    def step(self, closure=None):  # noqa: D102 (Adam's)
        params = [p for p in self.param_groups[0]["params"] if p.grad is not None]
        lists = self._lists(params) if closure is None and params else None
        if lists is None:
            return super().step(closure)  # the first step: Adam initializes its state
        exp_avgs, exp_avg_sqs, steps, counter = lists
        group = self.param_groups[0]
        beta1, beta2 = group["betas"]
        with torch.no_grad():
            counter.add_(1)
            torch._fused_adam_(
                params,
                [p.grad for p in params],
                exp_avgs,
                exp_avg_sqs,
                [],
                steps,
                amsgrad=False,
                lr=group["lr"],
                beta1=beta1,
                beta2=beta2,
                weight_decay=group["weight_decay"],
                eps=group["eps"],
                maximize=False,
                grad_scale=None,
                found_inf=None,
            )
        return None

    step.hooked = (
        True  # keeps Optimizer from wrapping step in its profiler scope and step-hook loop (about 25 µs a call)
    )

    def _lists(self, params: list[torch.Tensor]) -> tuple | None:
        """(exp_avg, exp_avg_sq, step lists, the step vector) of ``params``, kept between steps; None before Adam's
        state exists."""
        kept = getattr(self, "_kept", None)  # absent on an unpickled copy (Optimizer pickles only its state)
        if (
            kept is not None
            and len(kept[0]) == len(params)
            and all(a is b for a, b in zip(kept[0], params, strict=True))
        ):
            return kept[1]
        states = [self.state[p] for p in params]
        if any("step" not in s for s in states):
            return None
        counter = torch.stack([s["step"].reshape(()) for s in states]).to(
            torch.float32
        )  # the same counts, now one vector
        steps = list(counter.unbind())
        for s, v in zip(states, steps, strict=True):
            s["step"] = v
        self._kept = (params, ([s["exp_avg"] for s in states], [s["exp_avg_sq"] for s in states], steps, counter))
        return self._kept[1]

    def load_state_dict(self, state_dict) -> None:  # noqa: D102 (Adam's; the kept lists point at the old state)
        super().load_state_dict(state_dict)
        self._kept = None

    def zero_grad(self, set_to_none: bool = True) -> None:
        if not set_to_none:
            return super().zero_grad(set_to_none=False)
        for p in self.param_groups[0]["params"]:
            p.grad = None
        return None


def make_adam(params, lr: float) -> torch.optim.Adam:
    """Adam with the fused kernel on CPU (one kernel per step instead of one per tensor): :class:`LeanAdam`."""
    return LeanAdam(params, lr=lr)
