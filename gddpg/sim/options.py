"""The assembly env's options (:class:`EnvOptions`): each option's default and allowed range, checked in one place.

:class:`~gddpg.sim.env.AssemblyEnv`, :func:`~gddpg.sim.env.make_env` and the
commands' ``--env KEY=VALUE`` read the options from here; every error names
the option, its allowed range and the value given.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import Any

import numpy as np

from gddpg.sim.tasks import TASKS, ContactParams, task_geometry
from gddpg.validation import check_choice, check_count, check_number

ACTION_MODES = ("torque", "cartesian")
# Protective-stop limits (as a UR controller's "general limits" on tool force and TCP speed; the
# documentation's physics page). 150 N is UR's factory tool-force limit and ISO 10218-1:2006's static force bound for
# power and force limiting. The speed limit is not UR's factory 1.5 m/s but the honest impact speed below, a
# reduced-mode speed near a fixture: an arrival penetrates in proportion to its speed, the soft contact yielding for
# about its time constant (2 ms, the smallest MuJoCo allows at the 1 ms step) before it holds.
FORCE_LIMIT = 150.0  # N
# The arrival speed at the fixture or table up to which penetration was measured under 25 um (a quarter of the 0.1 mm
# clearance) at the default contact, 16 um at worst (`gddpg bench contact --impact-curve`); from 20 mm/s single arrivals
# passed it. Each rollout's fastest arrival is info["impact_speed"].
HONEST_IMPACT_SPEED = 0.015  # m/s
SPEED_LIMIT = HONEST_IMPACT_SPEED  # m/s


@dataclass(frozen=True)
class EnvOptions:
    """The options of one assembly env, checked on construction (a ValueError names the option and its allowed range).

    Numbers are stored as floats (ints for ``horizon``), ranges and choices as tuples.

    Args:
        task: one of :data:`gddpg.sim.tasks.TASKS`.
        clearance: hole width minus part width, m, in [0, 2e-3] (paper: 1e-4). With ``clearance_range`` or
            ``clearance_choices`` it is the tightest of them, at which the fixture is built.
        hole_offset: the true hole is moved from its nominal position by a
            uniform random vector in a disc of this radius (m, in [0, the
            hole's half-width]); the policy observes only the nominal hole.
        action_mode: "torque" (paper's simulation) or "cartesian" (paper's robot).
        horizon: control steps per episode (truncation), >= 1.
        control_dt: seconds per control step, in [timestep, 1] s and a multiple of ``timestep``.
        timestep: physics timestep, s, in [1e-5, 0.01].
        start_radius: the part starts above the nominal hole, laterally within
            a disc of this radius (m, in [0, 0.02]).
        start_height: height of the part's leading face above the opening (m, in [0, 0.05]).
        gravity_compensation: compensate gravity inside MuJoCo (True or False; default on).
        torque_scale: torque mode: an action of +-1 commands this fraction of
            the joint torque limits, in [1e-4, 1] (default 1, the full limits;
            learning on the insertion wants finer resolution near zero).
        terminate_on_success: end the episode (terminated) once seated (True or False).
        max_velocity: cartesian mode's speed for an action of 1, m/s, in [1e-4, 0.5].
        lowlevel_dt: cartesian mode's low-level control period, s, in
            [timestep, control_dt], dividing ``control_dt``.
        substep_diagnostics: step physics one timestep at a time and report
            ``max_penetration`` over every substep (slow; for tests; True or False).
        contact: part/fixture contact parameters (None: the default :class:`~gddpg.sim.tasks.ContactParams`).
        force_limit: tool-force limit of the protective stop, N, in [1, 1e4] (None: not monitored). The force is
            the wrist F/T reading, sampled every ``lowlevel_dt`` as a UR controller samples its own.
        speed_limit: TCP-speed limit of the protective stop, m/s, in [1e-3, 10], the part
            frame's linear speed (None: not monitored).
        protective_stop: end the episode (terminated) when a limit is crossed,
            charging it the remaining horizon at the worse of the final and the
            initial state's cost, so that a stop never pays. False (default):
            the limits are only monitored (``info["peak_force"]``,
            ``info["peak_speed"]``, ``info["impact_speed"]``, ``info["protective_stop"]``); trajectory
            optimization needs fixed-length episodes.
        clearance_range: (low, high) m, each in [0, 2e-3], low <= high: each episode draws its clearance
            uniformly in this range (the fixture's boxes are moved and resized in place). None: fixed ``clearance``.
        hole_estimate_noise: std (m, in [0, 0.01]) of the lateral error of a hole-pose
            estimate drawn per episode (as from a camera); the observation's
            hole frame is that estimate. None (default): the nominal hole.
        clearance_choices: two or more clearances (m, each in [0, 2e-3]): each episode draws one
            of them with equal probability (as ``clearance_range``, which it
            excludes; for weighting tight clearances, which a uniform range
            rarely draws). None: fixed ``clearance``.
        force_penalty: reward charge per newton by which a step's peak wrist
            force exceeds ``force_limit`` (N^-1, in [0, 1]; 0: the paper's cost
            alone). A soft protective stop that keeps episodes fixed-length;
            the step's excess is ``info["force_excess"]``.
        slow_zone: cartesian mode: height (m, in [0, 0.05]) above the hole's opening below which the low-level
            controller caps the part's speed at :data:`HONEST_IMPACT_SPEED`, as a robot's reduced-speed zone near a
            fixture does, so that no arrival outruns the contact model. None (default): no zone.
    """

    task: str = "lego-2x2"
    clearance: float = 1e-4
    hole_offset: float = 0.0
    action_mode: str = "torque"
    horizon: int = 150
    control_dt: float = 0.04
    timestep: float = 0.001
    start_radius: float = 0.002
    start_height: float = 0.004
    gravity_compensation: bool = True
    torque_scale: float = 1.0
    terminate_on_success: bool = False
    max_velocity: float = 0.02
    lowlevel_dt: float = 0.004
    substep_diagnostics: bool = False
    contact: ContactParams | None = None
    force_limit: float | None = FORCE_LIMIT
    speed_limit: float | None = SPEED_LIMIT
    protective_stop: bool = False
    clearance_range: tuple[float, float] | None = None
    hole_estimate_noise: float | None = None
    clearance_choices: tuple[float, ...] | None = None
    force_penalty: float = 0.0
    slow_zone: float | None = None

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:  # frozen: the checked value replaces the given one
            object.__setattr__(self, name, value)

        check_choice("task", self.task, TASKS)
        check_choice("action_mode", self.action_mode, ACTION_MODES)
        for name in ("gravity_compensation", "terminate_on_success", "substep_diagnostics"):
            put(name, _check_flag(name, getattr(self, name)))
        if self.contact is not None and not isinstance(self.contact, ContactParams):
            raise ValueError(
                f"contact must be None (the default contact) or a gddpg.sim.tasks.ContactParams; got {self.contact!r}"
            )
        clearance, clearance_range, clearance_choices = self.clearance, self.clearance_range, self.clearance_choices
        if clearance_range is not None:
            if not (isinstance(clearance_range, (tuple, list)) and len(clearance_range) == 2):
                raise ValueError(
                    f"clearance_range must be None or (low, high) in [0, 0.002] m; got {clearance_range!r}"
                )
            lo, hi = (check_number("clearance_range", c, 0.0, 0.002, unit=" m") for c in clearance_range)
            if lo > hi:
                raise ValueError(f"clearance_range must be (low, high) with low <= high; got {clearance_range!r}")
            clearance = lo  # built at the tightest: hole_offset is bounded by it
            put("clearance_range", (lo, hi))
        if clearance_choices is not None:
            if clearance_range is not None:
                raise ValueError(
                    "clearance_choices and clearance_range exclude each other: give one of them (or neither)"
                )
            if not (isinstance(clearance_choices, (tuple, list)) and len(clearance_choices) >= 2):
                raise ValueError(
                    "clearance_choices must be None or two or more clearances in [0, 0.002] m; "
                    f"got {clearance_choices!r}"
                )
            choices = tuple(check_number("clearance_choices", c, 0.0, 0.002, unit=" m") for c in clearance_choices)
            clearance = min(choices)  # built at the tightest, as for a range
            put("clearance_choices", choices)
        if self.hole_estimate_noise is not None:
            put(
                "hole_estimate_noise",
                check_number(
                    "hole_estimate_noise", self.hole_estimate_noise, 0.0, 0.01, unit=" m (None: the nominal hole)"
                ),
            )
        geometry = task_geometry(self.task, clearance)  # checks the clearance
        put("clearance", float(clearance))
        put(
            "hole_offset",
            check_number(
                "hole_offset", self.hole_offset, 0.0, geometry.hole_half_width, unit=" m (the hole's half-width)"
            ),
        )
        put("horizon", check_count("horizon", self.horizon))
        control_dt, lowlevel_dt = self.control_dt, self.lowlevel_dt  # as given, for the messages
        put("timestep", check_number("timestep", self.timestep, 1e-5, 0.01, unit=" s"))
        put("control_dt", check_number("control_dt", self.control_dt, self.timestep, 1.0, unit=" s"))
        if abs(self.n_substeps * self.timestep - self.control_dt) > 1e-9:
            raise ValueError(f"control_dt must be a multiple of timestep ({self.timestep:g} s); got {control_dt!r}")
        put("start_radius", check_number("start_radius", self.start_radius, 0.0, 0.02, unit=" m"))
        put("start_height", check_number("start_height", self.start_height, 0.0, 0.05, unit=" m"))
        put("max_velocity", check_number("max_velocity", self.max_velocity, 1e-4, 0.5, unit=" m/s"))
        put("lowlevel_dt", check_number("lowlevel_dt", self.lowlevel_dt, self.timestep, self.control_dt, unit=" s"))
        if self.n_substeps % self.lowlevel_substeps:
            raise ValueError(f"lowlevel_dt must divide control_dt ({self.control_dt:g} s); got {lowlevel_dt!r}")
        if self.force_limit is not None:
            put("force_limit", check_number("force_limit", self.force_limit, 1.0, 1e4, unit=" N (None: not monitored)"))
        if self.speed_limit is not None:
            put(
                "speed_limit",
                check_number("speed_limit", self.speed_limit, 1e-3, 10.0, unit=" m/s (None: not monitored)"),
            )
        put("protective_stop", _check_flag("protective_stop", self.protective_stop))
        put("force_penalty", check_number("force_penalty", self.force_penalty, 0.0, 1.0, unit=" per N"))
        if self.force_penalty and self.force_limit is None:
            raise ValueError(
                "force_penalty charges the force above force_limit: give a force_limit (N), or force_penalty=0"
            )
        put("torque_scale", check_number("torque_scale", self.torque_scale, 1e-4, 1.0))
        if self.slow_zone is not None:
            put("slow_zone", check_number("slow_zone", self.slow_zone, 0.0, 0.05, unit=" m (None: no zone)"))
            if self.action_mode != "cartesian":
                raise ValueError(
                    "slow_zone caps the cartesian controller's speed: it needs action_mode='cartesian' (torque mode "
                    "has no controller to cap); got action_mode='torque'"
                )

    @property
    def n_substeps(self) -> int:
        """Physics timesteps per control step."""
        return round(self.control_dt / self.timestep)

    @property
    def lowlevel_substeps(self) -> int:
        """Physics timesteps per low-level control period (at least 1)."""
        return max(1, round(self.lowlevel_dt / self.timestep))


def option_names(*, with_task: bool = True) -> list[str]:
    """The names of the assembly env's options, in :class:`EnvOptions`' order.

    Args:
        with_task: include ``task`` (which :func:`~gddpg.sim.env.make_env` takes as its own argument).
    """
    return [f.name for f in dataclasses.fields(EnvOptions) if with_task or f.name != "task"]


def flag_options() -> set[str]:
    """The options that are True or False (their ``--env`` value may also be written 1 or 0)."""
    return {name for name, tp in typing.get_type_hints(EnvOptions).items() if tp is bool}


def check_option_names(options: dict[str, Any], names: list[str], owner: str) -> None:
    """ValueError naming each key of ``options`` that is not in ``names``, and the options ``owner`` has.

    Args:
        options: the options given, by name.
        names: the options there are.
        owner: what has them, as the message names it (e.g. ``"task 'lego-2x2'"``).
    """
    unknown = sorted(set(options) - set(names), key=str)
    if unknown:
        raise ValueError(
            f"env option {', '.join(map(str, unknown))} is not an option of {owner}; its options are {', '.join(names)}"
        )


def env_options(*args: Any, **options: Any) -> EnvOptions:
    """:class:`EnvOptions` from positional and keyword options; an unknown keyword is a ValueError naming it and the
    options there are.

    Args:
        args: options by position, in :class:`EnvOptions`' order (``task`` first).
        options: options by name.
    """
    check_option_names(options, option_names(), "AssemblyEnv")
    return EnvOptions(*args, **options)


def _check_flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {value!r}")
    return bool(value)


__all__ = [
    "ACTION_MODES",
    "FORCE_LIMIT",
    "SPEED_LIMIT",
    "EnvOptions",
    "check_option_names",
    "env_options",
    "flag_options",
    "option_names",
]
