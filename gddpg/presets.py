"""Named settings: env options and per-algorithm config overrides under one name, selectable by it.

A preset is a setting a page of the documentation describes and a result
was measured in: ``paper`` (gddpg's defaults, the paper's regime),
``gentle`` (1 % of the torque limits, guided-DDPG's supervisor as printed),
``demo-cartesian`` (velocity commands, what ``gddpg demo`` trains in),
``robot`` (the paper's robot experiment in simulation) and ``pendulum``
(the RL Baselines3 Zoo's Pendulum-v1 tuning). ``gddpg train
--preset NAME`` and ``gddpg sweep --preset NAME`` apply one beneath their
own options (``--env`` and config flags or entry overrides win), and the
run records its name (:attr:`gddpg.rl.config.TrainConfig.preset`), so a
resume keeps it. It sits beneath :mod:`gddpg.algorithms` and imports
nothing of gddpg but :mod:`gddpg.rl.config`.

>>> from gddpg.presets import get_preset
>>> get_preset("gentle").env_options
{'torque_scale': 0.01}

Imports of gddpg: rl.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from gddpg.rl.config import TrainConfig

DEFAULT_PRESET = TrainConfig.preset  # "paper": what a run without --preset records


@dataclass(frozen=True)
class Preset:
    """A named setting.

    Args:
        name: how it is selected (``--preset NAME``).
        description: what it is, in one sentence.
        source: where it is described and measured (a documentation page, a shipped results directory).
        env_options: keyword arguments of ``gddpg.make_env`` it sets.
        env_overrides: algorithm name -> env options it sets for that algorithm only, over ``env_options`` (a
            protocol that gives one learner a larger start region than another).
        overrides: algorithm name -> config field -> value; an algorithm it does not name keeps its defaults
            (a guided-DDPG variant takes guided-ddpg's).
    """

    name: str
    description: str
    source: str
    env_options: dict[str, Any] = field(default_factory=dict)
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    env_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)

    def config_overrides(self, algo: str) -> dict[str, Any]:
        """The config overrides it makes for the registered algorithm ``algo`` (a copy; empty where it makes none)."""
        return dict(self.overrides.get(algo, {}))

    def env(self, env_options: dict[str, Any] | None = None, algo: str | None = None) -> dict[str, Any]:
        """Its env options (for the registered algorithm ``algo``, when given) with ``env_options`` (the user's
        ``--env``) applied over them."""
        return {**self.env_options, **self.env_overrides.get(algo, {}), **(env_options or {})}


# The RL Baselines3 Zoo's Pendulum-v1 hyperparameters (γ 0.98, learning rates 1e-3), 256x256 networks for every
# algorithm and 1000 random warm-up steps; DDPG explores with the Zoo's Gaussian noise of σ 0.1.
_PENDULUM = dict(
    hidden_sizes=(256, 256),
    gamma=0.98,
    tau=0.005,
    batch_size=256,
    actor_lr=1e-3,
    critic_lr=1e-3,
    learning_starts=1000,
)

# Guided-DDPG set for cartesian velocity commands (in units of max_velocity): DDPG's exploration noise, the
# supervisor's exploration at the full velocity (at 1 %, 0.2 mm/s, trajectory optimization alone seated nothing),
# its cost as printed, no bound on the actor (velocity commands cannot throw the arm) and the paper's quadratic Q^to
# (what the demo and the robot protocol were measured with).
_CARTESIAN_SUPERVISOR = dict(
    noise_sigma=0.2, trajopt_noise=1.0, trajopt_l2=0.0, supervisor_action_bound=0.0, q_method="quadratic"
)

PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            DEFAULT_PRESET,
            "The paper's task at full joint torques with Alg. 1's parameters of Sec. IV-A: gddpg's defaults.",
            "docs/settings/paper.md",
        ),
        Preset(
            "gentle",
            "1 % of the torque limits, guided-DDPG with the supervisor as printed and DDPG's exploration noise.",
            "docs/settings/gentle.md; results/lego-2x2-gentle/, results/ujoint-gentle/",
            {"torque_scale": 0.01},
            {
                "guided-ddpg": {
                    "noise_sigma": 0.2,
                    "trajopt_l2": 0.0,
                    "supervisor_state": "no-wrench",
                    "supervisor_action_bound": 0.0,
                    "q_method": "quadratic",
                },
            },
        ),
        Preset(
            "demo-cartesian",
            "Cartesian velocity commands, guided-DDPG's noise and supervisor set for them: what gddpg demo trains in.",
            "docs/settings/demo.md",
            {"action_mode": "cartesian"},
            {"guided-ddpg": dict(_CARTESIAN_SUPERVISOR)},
        ),
        Preset(
            "robot",
            "The paper's robot experiment in simulation: cartesian velocities, a hole estimate with 0.5 mm "
            "uncertainty, starts within 1 mm (DDPG) or 3 mm (guided-DDPG).",
            "docs/settings/robot.md",
            # Sec. IV-C: clearance below 0.2 mm (0.1 mm here, the simulated brick's), the hole's target position
            # with 0.5 mm uncertainty (a per-axis std of 0.25 mm: 2 std), translational velocities for the
            # end-effector tracked by a low-level controller
            {"action_mode": "cartesian", "clearance": 1e-4, "hole_estimate_noise": 2.5e-4},
            {"guided-ddpg": dict(_CARTESIAN_SUPERVISOR)},
            # "an exploration space bounded within 1 mm around the hole" for DDPG, "3 mm" for guided-DDPG
            {"ddpg": {"start_radius": 1e-3}, "guided-ddpg": {"start_radius": 3e-3}},
        ),
        Preset(
            "pendulum",
            "The RL Baselines3 Zoo's Pendulum-v1 tuning of DDPG, TD3 and SAC, with 256x256 networks.",
            "gddpg.benchmarks.pendulum (python -m gddpg bench pendulum)",
            {},
            {
                "ddpg": {**_PENDULUM, "noise": "gaussian", "noise_sigma": 0.1},
                "td3": dict(_PENDULUM),
                "sac": {**_PENDULUM, "alpha_lr": 1e-3},
            },
        ),
    )
}


def get_preset(name: str) -> Preset:
    """The preset called ``name`` (ValueError naming the choices otherwise)."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; presets are {', '.join(PRESETS)}")
    return PRESETS[name]


def describe() -> str:
    """Every preset as ``name: description``, joined by semicolons, for ``--help``."""
    return "; ".join(f"{p.name}: {p.description.rstrip('.')}" for p in PRESETS.values())


__all__ = ["DEFAULT_PRESET", "PRESETS", "Preset", "describe", "get_preset"]
