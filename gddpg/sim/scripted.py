"""A scripted insertion that knows the true hole pose: the physics yardstick.

It aligns the part above the hole, then descends at constant speed while
holding the lateral position and the orientation. In cartesian mode it
outputs velocity commands; in torque mode it converts the same twist to
torques with :func:`gddpg.sim.control.twist_to_ctrl`. ``lateral_error`` shifts
the point it aims at (a deliberately miscalibrated controller).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gddpg.sim.control import CartesianController, CartesianGains
from gddpg.sim.env import AssemblyEnv


class ScriptedInsertion:
    """Align-then-descend controller for an :class:`AssemblyEnv`.

    Args:
        env: the env (its true hole is read, which a learned policy cannot).
        lateral_error: (x, y) offset in m added to the aim point.
        hover: height above the opening where alignment happens (m).
        align_tolerance: lateral error (m) below which descent starts.
        descend_speed: m/s, from 1.5 mm above the opening on.
        approach_speed: m/s, above that.
        kp: gain (1/s) from the aim-point error to the velocity command.
        gains: torque mode only: the gains of the low-level law that turns the
            velocity command into torques at the control rate (the env's
            cartesian mode runs the same law at ``lowlevel_dt``).
    """

    def __init__(
        self,
        env: AssemblyEnv,
        lateral_error=(0.0, 0.0),
        hover: float = 0.003,
        align_tolerance: float = 1e-6,
        descend_speed: float = 0.002,
        approach_speed: float = 0.005,
        kp: float = 6.0,
        gains: CartesianGains | None = None,
    ):
        self.env = env
        self.lateral_error = np.asarray(lateral_error, dtype=float)
        self.hover, self.align_tolerance = hover, align_tolerance
        self.descend_speed, self.approach_speed = descend_speed, approach_speed
        self.kp = kp
        self.descending = False
        self.lowlevel = CartesianController(env.model, env.part_site, gains or CartesianGains(kp=6.0, ko=12.0))

    def reset(self) -> None:
        self.descending = False
        self.lowlevel.reset(self.env.data)

    def velocity(self) -> np.ndarray:
        env = self.env
        pos = env.data.site_xpos[env.part_site]
        aim = env.true_hole[:2] + self.lateral_error
        xy_err = aim - pos[:2]
        z_err = env.true_hole[2] + self.hover - pos[2]
        if not self.descending and np.linalg.norm(xy_err) < self.align_tolerance and abs(z_err) < 2e-4:
            self.descending = True
        height = pos[2] - env.true_hole[2]
        speed = self.descend_speed if height < 1.5e-3 else self.approach_speed
        vz = -speed if self.descending else self.kp * z_err
        v = np.array([*(self.kp * xy_err), vz])
        speed = np.linalg.norm(v)
        limit = env.max_velocity
        return v * (limit / speed) if speed > limit else v

    def __call__(self, observation: np.ndarray | None = None) -> np.ndarray:
        env = self.env
        v = self.velocity()
        if env.action_mode == "cartesian":
            return np.clip(v / env.max_velocity, -1.0, 1.0).astype(np.float32)
        return self.lowlevel.ctrl(env.data, v, env.control_dt).astype(np.float32)


@dataclass
class EpisodeSummary:
    success: bool  # seated at the end of the episode
    insertion_depth: float  # final, m
    max_depth: float  # deepest reached, m
    peak_force: float  # largest contact force seen at a control step, N
    max_penetration: float  # deepest contact penetration, m
    steps: int
    warnings: int


def record_episode(env: AssemblyEnv, policy, seed: int | None = None) -> dict[str, np.ndarray]:
    """Run one episode and keep a trace of it, one row per control step.

    Returns arrays ``time`` (s), ``depth`` (m), ``lateral`` (m), ``wrench``
    (F/T reading, sensor frame), ``contact`` (contact force on the part, world
    frame, N), ``success`` (bool), ``reward`` and ``action``.
    """
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    rows: dict[str, list] = {
        k: [] for k in ("time", "depth", "lateral", "wrench", "contact", "success", "reward", "action")
    }
    done, t = False, 0
    while not done:
        action = policy(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        t += 1
        done = terminated or truncated
        for key, value in (
            ("time", t * env.control_dt),
            ("depth", info["insertion_depth"]),
            ("lateral", info["lateral_error"]),
            ("wrench", env.wrist_wrench()),
            ("contact", env.contact_force()),
            ("success", info["success"]),
            ("reward", reward),
            ("action", action),
        ):
            rows[key].append(value)
    return {k: np.asarray(v) for k, v in rows.items()}


def run_episode(env: AssemblyEnv, policy, seed: int | None = None) -> EpisodeSummary:
    """Run one episode of ``policy`` (a callable obs -> action, with optional ``reset()``)."""
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    peak, pen, max_depth, steps = 0.0, 0.0, info["insertion_depth"], 0
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        peak, pen = max(peak, info["contact_force"]), max(pen, info["max_penetration"])
        max_depth = max(max_depth, info["insertion_depth"])
        steps += 1
        done = terminated or truncated
    return EpisodeSummary(info["success"], info["insertion_depth"], max_depth, peak, pen, steps, info["warnings"])
