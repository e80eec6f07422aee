"""The assembly environment: a UR5 inserting a held part into a fixture.

Layouts (documented in the guide's "The tasks and the environment" page)::

    observation (float64, 30) — what the policy sees, each block divided by a
    typical magnitude so every entry is of order one:
      [0:3]   part position in the *estimated* hole frame        / 0.01 m
      [3:6]   part orientation error (rotation vector)           / 0.1 rad
      [6:9]   part linear velocity (world)                       / 0.05 m/s
      [9:12]  part angular velocity (world)                      / 0.5 rad/s
      [12:15] wrist force (sensor frame)                         / 10 N
      [15:18] wrist torque (sensor frame)                        / 1 N m
      [18:24] joint positions                                    / pi rad
      [24:30] joint velocities                                   / 1 rad/s

    state (float64, 27) — a Markov state for trajectory optimization, SI units:
      [0:6] joint positions, [6:12] joint velocities, [12:21] the three cost
      points of the part minus their seated targets (true hole), [21:27] the
      wrist force/torque (the paper keeps F/T in the state).

    action (float32 in [-1, 1]):
      torque mode (6): normalized joint torques, times (150, 150, 150, 28, 28,
        28) N m, on top of gravity compensation;
      cartesian mode (3): part translational velocity command, times
        ``max_velocity``, tracked by :class:`gddpg.sim.control.CartesianController`
        running every ``lowlevel_dt``.

Cost (paper, Section IV-A): l(s, a) = 1e-4 ||a||_2 + sum_p ||FK_p(s) - p_tgt||_2
over the three cost points; reward = -l.
"""

from __future__ import annotations

import inspect
import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from gddpg.sim.control import CartesianController, orientation_error, site_jacobian
from gddpg.sim.cost import assembly_cost

# the env's names: importable from here as well as from their modules
from gddpg.sim.layout import (  # noqa: F401
    STATE_DIM,
    STATE_JOINT_POSITIONS,
    STATE_JOINT_VELOCITIES,
    STATE_POINT_ERRORS,
    STATE_WRENCH,
)
from gddpg.sim.options import (  # noqa: F401
    ACTION_MODES,
    FORCE_LIMIT,
    HONEST_IMPACT_SPEED,
    SPEED_LIMIT,
    EnvOptions,
    check_option_names,
    env_options,
    option_names,
)
from gddpg.sim.tasks import NOMINAL_HOLE_POS, TASKS, ContactParams, build_model, task_geometry

OBS_SCALE = np.concatenate(
    [
        np.full(3, 0.01),
        np.full(3, 0.1),
        np.full(3, 0.05),
        np.full(3, 0.5),
        np.full(3, 10.0),
        np.full(3, 1.0),
        np.full(6, math.pi),
        np.full(6, 1.0),
    ]
)
SUCCESS_TOLERANCE = 0.0005  # seated: within 0.5 mm of full depth, and inside the opening
# A pose with the tool pointing down above the nominal hole; IK starts here.
HOME_QPOS = np.array([-0.02, -1.421, 2.16, -2.31, -1.571, -1.591])


class AssemblyEnv(gym.Env):
    """Gymnasium env of one assembly task (see the module docstring for layouts).

    Args:
        args: options by position, in :class:`~gddpg.sim.options.EnvOptions`' order (``task`` first).
        options: options by name. :class:`~gddpg.sim.options.EnvOptions` lists each with its default
            and allowed range, and checks them (a ValueError names the option and its range).

    Attributes:
        options: the checked options; each is also an attribute of the env (``env.horizon``), and
            ``clearance`` there is the current episode's.
    """

    # every reward is -cost <= 0 (minus force and stop charges): no return, and no Q-value, is above 0;
    # the DDPG-family learners clip eq. (2)'s target here by default (their config's return_upper_bound="env")
    return_upper_bound: float = 0.0

    metadata = {"render_modes": []}

    def __init__(self, *args: Any, **options: Any):
        o = self.options = env_options(*args, **options)
        self.task, self.clearance, self.action_mode, self.horizon = o.task, o.clearance, o.action_mode, o.horizon
        self.hole_offset, self.start_radius, self.start_height = o.hole_offset, o.start_radius, o.start_height
        self.timestep, self.control_dt, self.n_substeps = o.timestep, o.control_dt, o.n_substeps
        self.lowlevel_dt, self.lowlevel_substeps, self.max_velocity = o.lowlevel_dt, o.lowlevel_substeps, o.max_velocity
        self.clearance_range, self.clearance_choices = o.clearance_range, o.clearance_choices
        self.hole_estimate_noise, self.torque_scale = o.hole_estimate_noise, o.torque_scale
        self.terminate_on_success, self.substep_diagnostics = o.terminate_on_success, o.substep_diagnostics
        self.force_limit, self.speed_limit, self.protective_stop = o.force_limit, o.speed_limit, o.protective_stop
        self.force_penalty, self.slow_zone = o.force_penalty, o.slow_zone
        self.geometry = task_geometry(o.task, o.clearance)

        self.model = build_model(self.geometry, self.timestep, o.contact or ContactParams())
        self.model.actuator_gear[:, 0] *= self.torque_scale  # gravity compensation keeps the full limits
        if not o.gravity_compensation:
            self.model.body_gravcomp[:] = 0.0
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.part_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "part")
        self.point_sites = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"point{i}") for i in range(len(self.geometry.target_points))
        ]
        self.ft_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ft_site")
        self.part_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "part")
        self._part_bodies = (self.part_body, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool"))
        self._is_part_geom = np.isin(m.geom_bodyid, self._part_bodies)
        self.nominal_hole = np.array(NOMINAL_HOLE_POS)
        self.true_hole = self.nominal_hole.copy()
        self.hole_estimate = self.nominal_hole.copy()  # where the policy believes the hole is (its observation's frame)
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "fixture")
        self._fixture_geoms = np.flatnonzero(m.geom_bodyid == body)[: len(self.geometry.fixture)]
        self.controller = CartesianController(m, self.part_site)
        self._home = self._solve_ik(HOME_QPOS, self.nominal_hole + np.array([0.0, 0.0, self.start_height]))

        n_act = m.nu if o.action_mode == "torque" else 3
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_SCALE.size,), np.float64)
        self.state_dim = 12 + 3 * len(self.point_sites) + 6
        self._t = 0
        self._last_action = np.zeros(n_act)
        self._velocity = np.zeros(6)
        self._peak_force, self._peak_speed, self._stop, self._start_cost, self._seated_at = 0.0, 0.0, None, 0.0, None
        self._impact_speed, self._touching, self._last_vel = None, False, np.zeros(3)
        self._step_force = 0.0  # the current step's peak wrist force (N)
        self._has_reset, self._closed = False, False  # Gymnasium's order: reset before step, nothing after close

    # ----- kinematics helpers -------------------------------------------------
    def _solve_ik(self, q0: np.ndarray, pos: np.ndarray, iters: int = 100) -> np.ndarray:
        """Joint angles that put the part frame at ``pos`` with the seated orientation."""
        m, d = self.model, self.data
        d.qpos[:] = q0
        for _ in range(iters):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            err = np.concatenate([pos - d.site_xpos[self.part_site], -orientation_error(d, self.part_site)])
            if np.max(np.abs(err)) < 1e-12:
                break
            jac = site_jacobian(m, d, self.part_site)
            d.qpos[:] += jac.T @ np.linalg.solve(jac @ jac.T + 1e-10 * np.eye(6), err)
        if np.max(np.abs(err)) > 1e-8:
            raise RuntimeError(f"inverse kinematics did not converge (error {np.max(np.abs(err)):.2e})")
        return d.qpos.copy()

    def _set_clearance(self, clearance: float) -> None:
        """Rebuild the fixture's geoms in place at ``clearance`` (the same primitives, moved and resized)."""
        geometry = task_geometry(self.task, clearance)
        m = self.model
        for g, prim in zip(self._fixture_geoms, geometry.fixture, strict=True):
            m.geom_size[g, : len(prim.size)] = prim.size
            m.geom_pos[g], m.geom_quat[g] = prim.pos, prim.quat
            m.geom_rbound[g] = np.linalg.norm(prim.size) if prim.kind == "box" else math.hypot(*prim.size[:2])
            m.geom_aabb[g] = np.concatenate(
                [np.zeros(3), prim.size if prim.kind == "box" else (prim.size[0], prim.size[0], prim.size[1])]
            )
        self.geometry, self.clearance = geometry, clearance

    def targets(self) -> np.ndarray:
        """World positions (P, 3) of the cost points when seated in the true hole."""
        return self.true_hole + np.array([0.0, 0.0, -self.geometry.depth]) + self.geometry.target_points

    # ----- gymnasium API ------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (Gymnasium's ``reset``); the env takes no reset ``options`` (a key there is a
        ValueError)."""
        if self._closed:
            raise gym.error.ClosedEnvironmentError("reset() on a closed AssemblyEnv: make a new env")
        if options:
            raise ValueError(
                f"reset options {', '.join(map(repr, options))} are not options of AssemblyEnv.reset, which takes none "
                "(the env's options go to make_env)"
            )
        super().reset(seed=seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        rng = self.np_random
        # the start first: a seed then gives the same start whatever the hole offset (none is drawn at 0),
        # and the same offset direction at every offset radius
        start = self.nominal_hole + np.append(_disc(rng, self.start_radius), self.start_height)
        self.true_hole = self.nominal_hole + np.append(_disc(rng, self.hole_offset), 0.0)
        if self.clearance_range is not None:  # drawn after the start and the offset: the same seed, the same start
            self._set_clearance(float(rng.uniform(*self.clearance_range)))
        elif self.clearance_choices is not None:
            self._set_clearance(self.clearance_choices[int(rng.integers(len(self.clearance_choices)))])
        self.hole_estimate = self.nominal_hole.copy()
        if self.hole_estimate_noise is not None:
            self.hole_estimate[:2] = self.true_hole[:2] + rng.normal(0.0, self.hole_estimate_noise, 2)
        d.mocap_pos[0] = self.true_hole
        d.qpos[:] = self._solve_ik(self._home, start, iters=30)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        self.controller.reset(d)
        self._t = 0
        self._last_action = np.zeros(self.action_space.shape)
        self._peak_force, self._peak_speed, self._stop, self._seated_at, self._step_force = 0.0, 0.0, None, None, 0.0
        self._impact_speed, self._touching, self._last_vel = None, len(self._part_contact_normals()) > 0, np.zeros(3)
        self._start_cost = assembly_cost(self._point_errors(), np.zeros(self.action_space.shape))
        self._has_reset = True
        return self._observation(), self._info(0.0)

    def close(self) -> None:
        self._closed = True
        super().close()

    def step(self, action):
        """One control step (Gymnasium's ``step``): ``action`` must have exactly the action space's shape; before
        ``reset`` or after ``close`` it raises."""
        if self._closed:
            raise gym.error.ClosedEnvironmentError("step() on a closed AssemblyEnv: make a new env")
        if not self._has_reset:
            raise gym.error.ResetNeeded("step() before reset(): call env.reset() first")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape} (the action space's); got {action.shape}"
            )
        if not np.all(np.isfinite(action)):
            raise ValueError("action must be finite")
        action = np.clip(action, -1.0, 1.0)
        self._last_action = action
        m, d = self.model, self.data
        max_pen, self._step_force = 0.0, 0.0
        if self.action_mode == "torque":
            d.ctrl[:] = action
        else:
            velocity = action * self.max_velocity
        # Physics in low-level periods: cartesian mode's controller runs between them, and the
        # protective-stop limits are sampled after each, as a UR controller samples its own.
        for _ in range(self.n_substeps // self.lowlevel_substeps):
            if self.action_mode == "cartesian":
                zone = self._zone_speed()
                d.ctrl[:] = self.controller.ctrl(
                    d, velocity, self.lowlevel_dt, zone, zone is not None and not self._touching
                )
            if self.substep_diagnostics:
                for _ in range(self.lowlevel_substeps):
                    mujoco.mj_step(m, d)
                    max_pen = max(max_pen, self._penetration())
            else:
                mujoco.mj_step(m, d, nstep=self.lowlevel_substeps)
            if self._monitor_limits() and self.protective_stop:
                break  # a stop cuts the motion at once (UR stop category 0)
        self._t += 1
        errors = self._point_errors()
        reward = -assembly_cost(errors, action)
        info = self._info(max(max_pen, self._penetration()))
        reward -= self.force_penalty * info["force_excess"]
        if self._stop is not None and "charge" not in self._stop:
            # A stop must never pay: it is charged the rest of the horizon at the worse of the final state's and the
            # initial state's cost, so ending early beats neither staying put nor going on. Computed at the crossing
            # with the stop off too, for a learner that keeps a monitored episode but charges it (the supervisor's).
            self._stop["charge"] = (self.horizon - self._t) * max(
                assembly_cost(errors, np.zeros_like(action)), self._start_cost
            )
            info["protective_stop"] = dict(self._stop)
        stopped = self.protective_stop and self._stop is not None
        if stopped:
            reward -= self._stop["charge"]
        terminated = bool(stopped or (self.terminate_on_success and info["success"]))
        truncated = self._t >= self.horizon and not terminated
        return self._observation(), float(reward), terminated, truncated, info

    def _monitor_limits(self) -> bool:
        """Track the episode's peak tool force, TCP speed and impact speed; True once a limit has been crossed."""
        d, vel = self.data, self._velocity
        force = math.hypot(*d.sensordata[:3].tolist())
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_SITE, self.part_site, vel, 0)
        speed = math.hypot(*vel[3:].tolist())
        normals = self._part_contact_normals()
        touching = len(normals) > 0
        if touching and not self._touching:
            # an arrival: the speed along the contacts' normals before it (the last sample without contact) or at
            # it, whichever is larger; sliding along a surface does not press into it
            arrival = float(np.max(np.abs(normals @ np.stack([self._last_vel, vel[3:]], axis=1))))
            self._impact_speed = arrival if self._impact_speed is None else max(self._impact_speed, arrival)
        self._touching = touching
        self._last_vel[:] = vel[3:]
        self._peak_force, self._peak_speed, self._step_force = (
            max(self._peak_force, force),
            max(self._peak_speed, speed),
            max(self._step_force, force),
        )
        if self._stop is None:
            for limit, value, bound in (
                ("force_limit", force, self.force_limit),
                ("speed_limit", speed, self.speed_limit),
            ):
                if bound is not None and value > bound:
                    self._stop = {"limit": limit, "value": value, "bound": bound, "step": self._t + 1}
                    break
        return self._stop is not None

    # ----- readouts -----------------------------------------------------------
    def _point_errors(self) -> np.ndarray:
        return self.data.site_xpos[self.point_sites] - self.targets()

    def _zone_speed(self) -> float | None:
        """The speed cap of the reduced-speed zone (``slow_zone``) where the part is in it, else None."""
        if self.slow_zone is None or -self.insertion_depth() >= self.slow_zone:
            return None
        return HONEST_IMPACT_SPEED

    def _part_contact_normals(self) -> np.ndarray:
        """The normals (k, 3) of the contacts at distance <= 0 between the part or its tool and anything else (the
        fixture, the table); (0, 3) when it touches nothing."""
        n = self.data.ncon
        if not n:
            return np.empty((0, 3))
        c = self.data.contact
        part = self._is_part_geom[c.geom[:n]]
        touching = (part[:, 0] != part[:, 1]) & (c.dist[:n] <= 0.0)
        return c.frame[:n][touching, :3]

    def _penetration(self) -> float:
        ncon = self.data.ncon
        return max(0.0, -float(np.min(self.data.contact.dist[:ncon]))) if ncon else 0.0

    def wrist_wrench(self) -> np.ndarray:
        """The F/T sensor reading [force (N); torque (N m)] in the sensor frame."""
        return self.data.sensordata[:6].copy()

    def contact_force(self) -> np.ndarray:
        """Total contact force on the tool and part, world frame (N)."""
        d, total, f6 = self.data, np.zeros(3), np.zeros(6)
        for i in range(d.ncon):
            mujoco.mj_contactForce(self.model, d, i, f6)
            # f6 is geom 0's push on geom 1 in the contact frame (normal = frame row 0).
            on_geom1 = d.contact.frame[i].reshape(3, 3).T @ f6[:3]
            total += -on_geom1 if self.model.geom_bodyid[d.contact.geom[i, 0]] in self._part_bodies else on_geom1
        return total

    def insertion_depth(self) -> float:
        """How far the part's leading face is below the true opening (m)."""
        return float(self.true_hole[2] - self.data.site_xpos[self.part_site, 2])

    def is_seated(self) -> bool:
        """Success: the leading face within 0.5 mm of full depth, inside the opening."""
        return (
            self.insertion_depth() >= self.geometry.depth - SUCCESS_TOLERANCE
            and self.lateral_error() < self.geometry.hole_half_width
        )

    def lateral_error(self) -> float:
        return float(np.linalg.norm(self.data.site_xpos[self.part_site, :2] - self.true_hole[:2]))

    def get_state(self) -> np.ndarray:
        """The Markov state vector (see the module docstring)."""
        d = self.data
        x = np.empty(STATE_DIM)
        x[STATE_JOINT_POSITIONS], x[STATE_JOINT_VELOCITIES], x[STATE_POINT_ERRORS], x[STATE_WRENCH] = (
            d.qpos,
            d.qvel,
            self._point_errors().ravel(),
            d.sensordata[:6],
        )
        return x

    def _observation(self) -> np.ndarray:
        d = self.data
        vel = np.empty(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_SITE, self.part_site, vel, 0)
        raw = np.concatenate(
            [
                d.site_xpos[self.part_site] - self.hole_estimate,
                orientation_error(d, self.part_site),
                vel[3:],
                vel[:3],
                d.sensordata[:6],
                d.qpos,
                d.qvel,
            ]
        )
        return raw / OBS_SCALE

    def _info(self, max_penetration: float) -> dict:
        seated = self.is_seated()
        if seated and self._seated_at is None:
            self._seated_at = self._t * self.control_dt
        return {
            "success": seated,
            "insertion_depth": self.insertion_depth(),
            "max_penetration": max_penetration,
            "contact_force": float(np.linalg.norm(self.contact_force())),
            "lateral_error": self.lateral_error(),
            "hole_offset": self.true_hole[:2] - self.nominal_hole[:2],
            "warnings": int(self.data.warning.number.sum()),
            "peak_force": self._peak_force,
            "peak_speed": self._peak_speed,
            "impact_speed": self._impact_speed,
            "protective_stop": dict(self._stop) if self._stop else None,
            "time_to_seat": self._seated_at,
            "force_excess": max(0.0, self._step_force - self.force_limit) if self.force_limit is not None else 0.0,
        }


def _disc(rng: np.random.Generator, radius: float) -> np.ndarray:
    """A uniform random point in a disc of ``radius``."""
    if radius <= 0.0:
        return np.zeros(2)
    r, a = radius * math.sqrt(rng.uniform()), rng.uniform(0.0, 2 * math.pi)
    return np.array([r * math.cos(a), r * math.sin(a)])


# help(AssemblyEnv) and gymnasium.make see the options by name, with their defaults
_SELF = inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)
AssemblyEnv.__init__.__signature__ = inspect.Signature([_SELF, *inspect.signature(EnvOptions).parameters.values()])


def registered_env(**options) -> AssemblyEnv:
    """The entry point of the Gymnasium ids (``gddpg/LegoInsertion-v0``): an option AssemblyEnv does not have is a
    ValueError naming it."""
    return AssemblyEnv(**options)


registered_env.__signature__ = inspect.signature(EnvOptions)
registered_env.metadata = AssemblyEnv.metadata  # gymnasium.make reads its entry point's render modes


def make_env(task: str = "lego-2x2", **options) -> gym.Env:
    """An assembly env by task name (:data:`TASKS`), or any registered Gymnasium id.

    An option the assembly env does not have is a ValueError naming it and the options it has.

    Args:
        task: an assembly task (:data:`TASKS`) or a registered Gymnasium id.
        options: the env's options (for an assembly task, :class:`~gddpg.sim.options.EnvOptions` but ``task``).
    """
    if task in TASKS:
        check_option_names(options, option_names(with_task=False), f"task {task!r}")
        return AssemblyEnv(task, **options)
    if task in gym.registry:
        return gym.make(task, **options)
    raise ValueError(f"task must be one of {', '.join(TASKS)} or a registered Gymnasium id; got {task!r}")


def env_option_names(task: str) -> list[str] | None:
    """The keyword options ``make_env(task, ...)`` takes (None when they cannot be told, e.g. an env taking
    ``**kwargs``).

    Args:
        task: an assembly task (:data:`TASKS`) or a registered Gymnasium id.
    """
    if task in TASKS:
        return option_names(with_task=False)
    if task not in gym.registry:
        return None
    spec = gym.spec(task)
    try:
        creator = (
            gym.envs.registration.load_env_creator(spec.entry_point)
            if isinstance(spec.entry_point, str)
            else spec.entry_point
        )
        params = inspect.signature(creator).parameters.values()
    except Exception:
        return None
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    make = [
        p.name
        for p in inspect.signature(gym.make).parameters.values()
        if p.kind is p.KEYWORD_ONLY or (p.kind is p.POSITIONAL_OR_KEYWORD and p.name != "id")
    ]
    return sorted({p.name for p in params if p.name != "self"} | set(spec.kwargs) | set(make))


def make_task_env(task: str, options: dict[str, Any] | None = None) -> gym.Env:
    """``make_env(task, **options)``; an option the task does not have is a ValueError naming it and the options it has.

    Args:
        task: an assembly task (:data:`TASKS`) or a registered Gymnasium id.
        options: the env's options by name (None: none).
    """
    options = dict(options or {})
    if not isinstance(task, str):
        raise ValueError(f"task must be a task name or a Gymnasium id (a string); got {task!r}")
    allowed = env_option_names(task)
    if allowed is not None:
        check_option_names(options, allowed, f"task {task!r}")
    try:
        return make_env(task, **options)
    except TypeError as e:  # an env whose options could not be listed beforehand
        raise ValueError(f"env options {', '.join(map(str, options))} do not fit task {task!r}: {e}") from e
