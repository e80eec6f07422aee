"""An industrial baseline: force-guided spiral search, as commercial insertion skills do it.

It knows only the *nominal* hole (a taught position; the env's ``hole_estimate``), its own kinematics and
its wrist F/T sensor, as a robot program would. Phases:

1. ``approach``: move above the nominal hole and descend at ``approach_speed``
   until the tared wrist force exceeds ``touch_force`` (contact with the rim
   or the floor of the hole).
2. ``search``: hold a downward force ``search_force`` (a force loop on z) and
   move the contact point along an Archimedean spiral around the nominal
   hole, rings ``pitch`` apart, at ``search_speed``, out to ``max_radius``.
3. ``insert``: when the part's face has dropped ``drop`` below the height of
   first contact, the part has found the opening: stop the spiral (laterally
   compliant: zero lateral velocity command) and push down at
   ``insert_speed`` with the same force loop until seated or the episode ends.

Its velocity commands go through the env's cartesian controller in cartesian
mode, or :class:`gddpg.sim.control.CartesianController`'s law in torque mode,
exactly as :class:`gddpg.sim.scripted.ScriptedInsertion`'s do. It is a policy
(``reset()``, ``__call__(obs) -> action``) for ``gddpg evaluate`` / ``adapt``.

Defaults (documented in the guide, "Reproducing the paper's experiments", the industrial baseline): a pitch of 0.1 mm,
about the capture range at 0.1 mm clearance with the 20 µm edge break; 10 N
of search force (a typical setting of force-controlled search skills, and
small against the 150 N protective-stop limit); 10 mm/s along the spiral,
inside the 15 mm/s speed limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gddpg.sim.control import CartesianController, CartesianGains
from gddpg.sim.env import AssemblyEnv


@dataclass
class SpiralParams:
    """Parameters of :class:`SpiralSearch` (SI units).

    Args:
        approach_speed: descent speed before contact, m/s.
        touch_force: tared upward force that counts as contact, N.
        search_force: downward force held while searching and inserting, N.
        force_gain: z velocity per newton of force error, m/s/N.
        pitch: distance between the spiral's rings, m.
        search_speed: speed along the spiral, m/s.
        max_radius: the spiral restarts from the centre beyond this radius, m.
        drop: face drop below the first-contact height that ends the search, m.
        insert_speed: downward speed command while inserting, m/s.
        insert_timeout: an insertion that has not gone ``engaged`` below the first-contact height
            within this time was a false drop (the part tipped on the rim): the spiral resumes, s.
        engaged: depth below the first-contact height that confirms the part is in the opening, m.
        kp: lateral position gain toward the spiral point, 1/s.
        max_speed: cap on the commanded speed, m/s (inside the protective stop's speed limit).
    """

    approach_speed: float = 0.005
    touch_force: float = 2.0
    search_force: float = 10.0
    force_gain: float = 0.002
    pitch: float = 1e-4
    search_speed: float = 0.01
    max_radius: float = 0.006
    drop: float = 3e-4
    insert_speed: float = 0.012
    insert_timeout: float = 0.4
    engaged: float = 1e-3
    kp: float = 8.0
    max_speed: float = 0.012


class SpiralSearch:
    """Force-guided spiral search for an :class:`AssemblyEnv` (see the module docstring)."""

    def __init__(self, env: AssemblyEnv, params: SpiralParams | None = None):
        self.env, self.p = env, params or SpiralParams()
        for name, value in vars(self.p).items():
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"SpiralParams.{name} must be a positive number; got {value!r}")
        self.lowlevel = CartesianController(env.model, env.part_site, CartesianGains(kp=6.0, ko=12.0))
        self.reset()

    def reset(self) -> None:
        env = self.env
        self.phase, self.theta, self.contact_z, self.insert_steps = "approach", 0.0, None, 0
        self.tare = self._force_world()  # at rest after env.reset: the tool's weight
        self.lowlevel.reset(env.data)

    def _force_world(self) -> np.ndarray:
        """The wrist sensor's force on the tool, in the world frame (the robot knows its own kinematics)."""
        d = self.env.data
        return d.site_xmat[self.env.ft_site].reshape(3, 3) @ d.sensordata[:3]

    def _pushback(self) -> float:
        """How hard the environment pushes the part up, N (tared F/T; the flange pushes down by as much)."""
        return float(-(self._force_world() - self.tare)[2])

    def _spiral_point(self) -> np.ndarray:
        """Advance along r = pitch * theta / 2 pi by one control step at ``search_speed``; the point, world xy."""
        p, dt = self.p, self.env.control_dt
        a = p.pitch / (2 * math.pi)
        r = max(a * self.theta, p.pitch / 2)
        self.theta += min(p.search_speed * dt / r, math.pi / 4)  # arc length per step, at most an eighth of a turn
        if a * self.theta > p.max_radius:
            self.theta = 0.0
        r = a * self.theta
        return self.env.hole_estimate[:2] + r * np.array([math.cos(self.theta), math.sin(self.theta)])

    def velocity(self) -> np.ndarray:
        """The part velocity command for this control step (world frame, m/s)."""
        env, p = self.env, self.p
        pos = env.data.site_xpos[env.part_site]
        push = self._pushback()
        if self.phase == "approach" and push > p.touch_force:
            self.phase, self.contact_z = "search", float(pos[2])
        if self.phase == "search" and pos[2] < self.contact_z - p.drop:
            self.phase, self.insert_steps = "insert", 0
        if self.phase == "insert":
            self.insert_steps += 1
            if pos[2] > self.contact_z - p.engaged and self.insert_steps * env.control_dt > p.insert_timeout:
                self.phase = "search"  # a false drop: tipped on the rim, not in the opening
        if self.phase == "approach":
            xy = p.kp * (env.hole_estimate[:2] - pos[:2])
            vz = -p.approach_speed
        else:
            xy = p.kp * (self._spiral_point() - pos[:2]) if self.phase == "search" else np.zeros(2)
            # force loop: down while the push is below the set force, capped at the insertion speed
            vz = float(np.clip(-p.force_gain * (p.search_force - push), -p.insert_speed, p.insert_speed))
        return np.array([*xy, vz])

    def __call__(self, observation: np.ndarray | None = None) -> np.ndarray:
        env = self.env
        v = self.velocity()
        speed = float(np.linalg.norm(v))
        v = v * (self.p.max_speed / speed) if speed > self.p.max_speed else v
        if env.action_mode == "cartesian":
            return np.clip(v / env.max_velocity, -1.0, 1.0).astype(np.float32)
        return self.lowlevel.ctrl(env.data, v, env.control_dt).astype(np.float32)
