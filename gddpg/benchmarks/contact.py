"""``gddpg bench contact``: contact honesty at the forces and speeds of full joint torques.

Each scenario drives the part with a wrench (or from an initial velocity) for a
fixed time, stepping physics with ``substep_diagnostics`` so the deepest
contact penetration over every 1 ms substep is seen, and reports it with the
peak contact force. The scenarios are the rows of the physics page's bounds table and
are also the seeded cases of ``tests/test_physics.py``:

- ``press``: pushing down on the rim, laterally off the opening, with a force
  ramped to ``force`` and held;
- ``push``: sideways inside the hole at 3 mm depth with ``force``;
- ``impact``: arriving at ``speed`` on the rim (off the opening) or on the
  floor of the hole (aligned), then pressing on;
- ``table``: pressing on and hitting the table plane away from the fixture.

Last line: ``contact_max_penetration_um <worst over the in-limit rows>``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import mujoco
import numpy as np

from gddpg.options import int_arg
from gddpg.sim.control import orientation_error, site_jacobian
from gddpg.sim.env import FORCE_LIMIT, SPEED_LIMIT, AssemblyEnv
from gddpg.sim.scripted import ScriptedInsertion
from gddpg.sim.tasks import ContactParams

KP, KD = 3000.0, 100.0  # N/m, N s/m: the held directions of the wrench controller
KO, DO = 30.0, 1.0  # N m/rad, N m s/rad: orientation hold


@dataclass
class ContactResult:
    max_penetration: float  # m, deepest contact over every substep
    peak_force: float  # N, largest contact force at a control step
    final_depth: float  # m below the opening (negative: above)
    below_rim_outside: bool  # the part's face ever below the opening while laterally off it


def _env(task: str, clearance: float, **options) -> AssemblyEnv:
    return AssemblyEnv(
        task,
        clearance=clearance,
        start_radius=0.0,
        start_height=0.0,
        substep_diagnostics=True,
        force_limit=None,
        speed_limit=None,
        **options,
    )


def _place(env: AssemblyEnv, pos: np.ndarray, velocity: np.ndarray | None = None) -> None:
    """Put the part frame at ``pos`` (seated orientation), moving at ``velocity`` (m/s)."""
    m, d = env.model, env.data
    env.reset(seed=0)
    d.qpos[:] = env._solve_ik(d.qpos.copy(), pos)
    d.qvel[:] = 0.0
    if velocity is not None:
        mujoco.mj_forward(m, d)
        d.qvel[:] = np.linalg.solve(site_jacobian(m, d, env.part_site), np.concatenate([velocity, np.zeros(3)]))
    mujoco.mj_forward(m, d)


def _wrench_ctrl(env: AssemblyEnv, force: np.ndarray, free: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Motor commands for a part wrench: ``force`` along the ``free`` axes, a stiff hold of ``ref`` on the others."""
    m, d = env.model, env.data
    pos = d.site_xpos[env.part_site]
    vel = np.empty(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, env.part_site, vel, 0)
    f = np.where(free, force, KP * (ref - pos) - KD * vel[3:])
    torque = -KO * orientation_error(d, env.part_site) - DO * vel[:3]
    tau = site_jacobian(m, d, env.part_site).T @ np.concatenate([f, torque])
    return np.clip(tau / m.actuator_gear[:, 0], -1.0, 1.0)


def _drive(
    env: AssemblyEnv, force: np.ndarray, free: np.ndarray, seconds: float, ramp: float = 0.2, approach: float = 0.0
) -> ContactResult:
    """Apply ``force`` along the ``free`` axes for ``seconds`` (ramped over ``ramp`` s).

    With ``approach`` > 0 (m/s), the free axes first track that speed toward
    ``force``'s direction until the part touches, so it arrives at that speed.
    """
    ref = env.data.site_xpos[env.part_site].copy()
    pen, peak, outside = 0.0, 0.0, False
    touched = 0 if approach <= 0.0 else None  # control step of first touch
    direction = force / max(np.linalg.norm(force), 1e-12)
    vel = np.empty(6)
    for k in range(round(seconds / env.control_dt)):
        if touched is not None:
            f = min(1.0, (k + 1 - touched) * env.control_dt / ramp) * force if ramp > 0 else force
        else:
            mujoco.mj_objectVelocity(env.model, env.data, mujoco.mjtObj.mjOBJ_SITE, env.part_site, vel, 0)
            f = 2000.0 * (approach * direction - vel[3:])  # N s/m: holds the approach speed
        _, _, _, _, info = env.step(_wrench_ctrl(env, f, free, ref))
        if touched is None and info["contact_force"] > 0.0:
            touched = k + 1
        pen, peak = max(pen, info["max_penetration"]), max(peak, info["contact_force"])
        # below the opening while laterally off it: through the rim (the fixture is 2.4 cm wide; the table is farther)
        outside |= info["insertion_depth"] > 1e-4 and env.geometry.hole_half_width < info["lateral_error"] < 0.03
    return ContactResult(pen, peak, env.insertion_depth(), outside)


def press(
    force: float, offset: float, clearance: float = 1e-4, task: str = "lego-2x2", direction: float = 0.0
) -> ContactResult:
    """Press down with ``force`` (N) on the rim, the part ``offset`` (m) off the opening's centre along ``direction``
    (rad)."""
    env = _env(task, clearance)
    lateral = offset * np.array([np.cos(direction), np.sin(direction), 0.0])
    _place(env, env.true_hole + lateral + [0.0, 0.0, 1e-5])
    return _drive(env, np.array([0.0, 0.0, -force]), np.array([False, False, True]), 0.6)


def push(force: float, clearance: float, depth: float = 0.003, task: str = "lego-2x2") -> ContactResult:
    """Push sideways (+x) with ``force`` (N) with the part aligned ``depth`` (m) into the hole, z held."""
    env = _env(task, clearance)
    _place(env, env.true_hole + [clearance / 2, 0.0, -depth])  # touching the +x wall: a press, not an impact
    return _drive(env, np.array([force, 0.0, 0.0]), np.array([True, False, False]), 0.6)


def impact(
    speed: float,
    offset: float,
    clearance: float = 1e-4,
    task: str = "lego-2x2",
    press_force: float = FORCE_LIMIT / 2,
    gap: float = 3e-4,
    **options,
) -> ContactResult:
    """Arrive at ``speed`` (m/s) straight down from ``gap`` (m) above, ``offset`` (m) off-centre (0: on the hole's
    floor), then press; ``options`` go to the env (timestep, contact)."""
    env = _env(task, clearance, **options)
    floor = -env.geometry.depth if offset == 0.0 else 0.0
    _place(env, env.true_hole + [offset, 0.0, floor + gap], np.array([0.0, 0.0, -speed]))
    return _drive(env, np.array([0.0, 0.0, -press_force]), np.array([False, False, True]), 0.4, approach=speed)


# arrival distances (m): the arrival's phase within the 1 ms step moves the deepest penetration by up to 2x
IMPACT_GAPS = (3e-4, 3.37e-4, 3.71e-4, 4.13e-4)
CURVE_SPEEDS = (0.015, 0.025, 0.05, 0.1, 0.15, 0.2, 0.3)  # m/s
# (name, env options): the default contact, then the levers a finer contact would need. MuJoCo keeps solref's time
# constant >= 2 timesteps (its refsafe rule; below that the step diverges), so a stiffer contact costs a finer step.
CONTACT_LEVERS: tuple[tuple[str, dict], ...] = (
    ("1 ms step, time constant 2 ms (default)", {}),
    ("0.25 ms step, time constant 2 ms", {"timestep": 2.5e-4}),
    ("0.5 ms step, time constant 1 ms", {"timestep": 5e-4, "contact": ContactParams(solref=(1e-3, 1.0))}),
    ("0.25 ms step, time constant 0.5 ms", {"timestep": 2.5e-4, "contact": ContactParams(solref=(5e-4, 1.0))}),
)


def worst_impact(speed: float, gaps: tuple[float, ...] = IMPACT_GAPS, **options) -> float:
    """The deepest penetration (m) over arrivals at ``speed`` (m/s) on the rim (3 mm off) and on the hole's floor, each
    from every distance in ``gaps`` (m), then pressing at 75 N; ``options`` go to the env (timestep, contact)."""
    return max(impact(speed, offset, gap=gap, **options).max_penetration for gap in gaps for offset in (3e-3, 0.0))


def table(force: float = 0.0, speed: float = 0.0) -> ContactResult:
    """Press (``force``, N) or hit (``speed``, m/s) the table plane 15 cm from the fixture."""
    env = _env("lego-2x2", 1e-4)
    pos = env.nominal_hole + [0.0, 0.15, -env.nominal_hole[2] + (1e-5 if force else 3e-4)]
    _place(env, pos, np.array([0.0, 0.0, -speed]))
    return _drive(
        env, np.array([0.0, 0.0, -(force or FORCE_LIMIT / 2)]), np.array([False, False, True]), 0.4, approach=speed
    )


def random_episodes(
    task: str, episodes: int, seed: int = 0, noise: float | None = None, stop: bool = True
) -> tuple[float, float, int]:
    """Episodes with the protective stop on (``stop``): (deepest penetration before a stop, in a stopping step, stops).

    ``noise`` None: uniform random full joint torques. Otherwise the scripted
    insertion (which knows the hole) with Gaussian torque noise of this std,
    a fraction of the limits: contact-rich episodes that sometimes cross a limit.
    """
    env = AssemblyEnv(task, horizon=150, substep_diagnostics=True, protective_stop=stop)
    rng = np.random.default_rng(seed)
    policy = None if noise is None else ScriptedInsertion(env)
    before, at_stop, stops = 0.0, 0.0, 0
    for episode in range(episodes):
        env.reset(seed=seed * 100_000 + episode)
        if policy is not None:
            policy.reset()
        done = False
        while not done:
            if policy is None:
                action = rng.uniform(-1.0, 1.0, env.action_space.shape)
            else:
                action = np.clip(policy() + rng.normal(0.0, noise, env.action_space.shape), -1.0, 1.0)
            _, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if terminated and info["protective_stop"] is not None:
                at_stop, stops = max(at_stop, info["max_penetration"]), stops + 1
            else:
                before = max(before, info["max_penetration"])
    return before, at_stop, stops


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--impact-curve",
        action="store_true",
        help="print penetration against arrival speed for the default contact and finer ones, then stop",
    )
    parser.add_argument(
        "--random-episodes",
        type=int_arg,
        default=20,
        help="random full-torque episodes per task with the stop on (default 20)",
    )
    parser.add_argument(
        "--unstopped-episodes",
        type=int_arg,
        default=0,
        help="the same with the stop off, to show what it prevents (default 0; slow)",
    )


def print_impact_curve() -> None:
    """Deepest penetration against arrival speed for the default contact and each lever (:data:`CONTACT_LEVERS`)."""
    print(f"deepest penetration (um) over {2 * len(IMPACT_GAPS)} arrivals per speed (m/s):")
    print(f"{'contact':40s} " + " ".join(f"{v:>6g}" for v in CURVE_SPEEDS))
    for name, options in CONTACT_LEVERS:
        row = [worst_impact(v, **options) * 1e6 for v in CURVE_SPEEDS]
        print(f"{name:40s} " + " ".join(f"{p:6.0f}" for p in row), flush=True)


def run(args: argparse.Namespace) -> int:
    if args.impact_curve:
        print_impact_curve()
        return 0
    for name in ("random_episodes", "unstopped_episodes"):
        if getattr(args, name) < 0:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 0; got {getattr(args, name)}")
    rows: list[tuple[str, ContactResult]] = []
    for off in (1e-3, 3e-3):
        rows.append((f"press {FORCE_LIMIT:g} N on the rim, {off * 1e3:g} mm off", press(FORCE_LIMIT, off)))
    for clearance in (0.0, 1e-6, 1e-4):
        rows.append(
            (
                f"push {FORCE_LIMIT:g} N sideways at 3 mm depth, clearance {clearance * 1e6:g} um",
                push(FORCE_LIMIT, clearance),
            )
        )
    for off in (3e-3, 0.0):
        where = "the rim, 3 mm off" if off else "the hole's floor"
        rows.append((f"impact {SPEED_LIMIT * 1e3:g} mm/s on {where}", impact(SPEED_LIMIT, off)))
    rows.append((f"table: press {FORCE_LIMIT:g} N", table(force=FORCE_LIMIT)))
    rows.append((f"table: impact {SPEED_LIMIT * 1e3:g} mm/s", table(speed=SPEED_LIMIT)))
    worst = 0.0
    print(f"{'case':58s} {'penetration um':>15s} {'peak force N':>13s} {'below rim outside':>18s}")
    for name, r in rows:
        worst = max(worst, r.max_penetration)
        print(
            f"{name:58s} {r.max_penetration * 1e6:15.1f} {r.peak_force:13.1f} {str(r.below_rim_outside):>18s}",
            flush=True,
        )
    for speed in (0.1, 0.3, 1.0):  # beyond the speed limit: what the stop protects against
        r = impact(speed, 3e-3)
        print(
            f"{f'(beyond the limit) impact {speed * 1e3:g} mm/s on the rim, 3 mm off':58s} "
            f"{r.max_penetration * 1e6:15.1f} {r.peak_force:13.1f} {str(r.below_rim_outside):>18s}"
        )
    if args.random_episodes:
        from gddpg.sim.tasks import TASKS

        for task in TASKS:
            before, at_stop, stops = random_episodes(task, args.random_episodes)
            worst = max(worst, before)
            print(
                f"random full torques, {task}: {stops}/{args.random_episodes} stopped; deepest penetration "
                f"{before * 1e6:.1f} um before a stop, {at_stop * 1e6:.1f} um in the stopping step"
            )
    if args.unstopped_episodes:
        from gddpg.sim.tasks import TASKS

        for task in TASKS:
            deepest, _, _ = random_episodes(task, args.unstopped_episodes, stop=False)
            print(
                f"(beyond the limits) random full torques, stop off, {task}: deepest penetration "
                f"{deepest * 1e3:.2f} mm in {args.unstopped_episodes} episodes",
                flush=True,
            )
    print(f"contact_max_penetration_um {worst * 1e6:.1f}")
    return 0
