"""The semi-supervisor on its own: how many rollouts trajectory optimization needs to insert the brick.

Guided-DDPG can learn from its supervisor only what the supervisor can do.
This runs :class:`gddpg.gps.TrajectoryOptimizer` (fitted dynamics, KL-
constrained LQG) from a zero-mean controller whose std is ``--init-std``
of the actuator limits (0.01: 1.5 N m on the UR5's big joints, 0.28 N m on
the wrist, at any ``torque_scale``; :func:`gddpg.sim.supervisor.action_std`),
N = 5 rollouts per iteration, on lego-2x2 in torque mode at the env's
default full joint torques (the paper's regime), for ``--seeds`` seeds.
The supervisor's cost is the paper's plus ``--l2`` times the GPS reference's
quadratic point term (:class:`gddpg.gps.AssemblyCost`; ``--l2 0`` is the
paper's cost as printed), updates that make the samples ``--reject-factor``
times costlier are redone smaller (0: never, as GPS), its state ``--state`` (default: without the wrench and
with the cost points' velocities, as guided-DDPG's). Per seed it prints each iteration's mean episode cost,
the fraction of its rollouts seated at the end and the trust region's
multiplier, then the rollouts until that fraction first reaches
``--threshold`` and the mean seated fraction over the iterations after that
one. Then where the rollouts that did not seat ended
(:func:`unseated_ends`): how many stopped above the opening, at each shape
match of the task (the U-joint has two) or past the last one short of full
depth, with their median depth and lateral error, how far they still went down in the
last ``END_STEPS`` control steps (:func:`end_descent`: about 0 when jammed or
resting) and the contact force at the end. Last two lines: ``supervisor_mean_seated_after_threshold`` (per seed,
``-`` where never reached or reached at the last iteration) and
``supervisor_median_rollouts_to_threshold <n>`` (``> budget`` where the
median seed never got there).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gddpg.experiments.analysis import Spread
from gddpg.options import int_arg

END_STEPS = 10  # the window of end_descent: 0.4 s at the env's default 25 Hz control (control_dt 0.04 s)
DEFAULT_ENV: tuple[str, ...] = ()  # the env's defaults: full joint torques (torque_scale=1.0), the paper's regime


def unseated_ends(
    finals: list[dict],
    stages: tuple[float, ...],
    depth: float,
    tol: float = 5e-4,
    keys: tuple[str, ...] = ("lateral_error",),
) -> list[tuple[str, int, dict[str, float]]]:
    """Where rollouts that did not seat ended: (band, count, {key: median}) for each depth band.

    Args:
        finals: the last ``info`` of each unseated rollout (``insertion_depth`` in m, and each of ``keys``).
        stages: depths of the task's successive shape matches (:attr:`gddpg.sim.tasks.TaskGeometry.stages`);
            empty means one match at the opening.
        depth: full depth (m below the opening) at which the part is seated.
        tol: half-width of the band "at a match" (m); the env's seated test allows 0.5 mm.
        keys: the quantities whose median each band reports (default the lateral error, m).

    Bands, in order: at or above the first match (depth < stages[0] + tol), then for each
    later match between it and the one before, and at it (within ``tol``), and last past the
    last match, short of full depth. A band with no rollout has medians of NaN.
    """
    marks = tuple(stages) or (0.0,)
    names = [f"at or above match 1 ({1e3 * marks[0]:g} mm)"]
    edges = [marks[0] + tol]
    for i in range(1, len(marks)):
        names += [f"between matches {i} and {i + 1}", f"at match {i + 1} ({1e3 * marks[i]:g} mm)"]
        edges += [marks[i] - tol, marks[i] + tol]
    names.append(f"past match {len(marks)}, short of {1e3 * depth:g} mm")
    d = np.array([f["insertion_depth"] for f in finals], dtype=float)
    values = {k: np.array([f[k] for f in finals], dtype=float) for k in keys}
    band = np.searchsorted(np.array(edges), d, side="right")  # index of the first edge above each depth
    return [
        (
            name,
            int((band == b).sum()),
            {k: float(np.median(v[band == b])) if (band == b).any() else float("nan") for k, v in values.items()},
        )
        for b, name in enumerate(names)
    ]


def end_descent(states: np.ndarray, steps: int) -> float:
    """How far the part went down in a rollout's last ``steps`` control steps (m; the mean of its three cost points'
    heights).

    Args:
        states: the rollout's states, (T + 1, dX), with the cost points' errors at
            :data:`gddpg.sim.layout.STATE_POINT_ERRORS` (every supervisor state keeps them there).
        steps: how many of the last control steps, < T + 1.

    About 0 for a part that is jammed or resting; positive while it still descends.
    """
    from gddpg.sim.layout import STATE_POINT_ERRORS

    height = states[:, STATE_POINT_ERRORS][:, 2::3].mean(axis=1)  # z of each point minus its seated target
    return float(height[-1 - steps] - height[-1])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="lego-2x2", help="gddpg task (default lego-2x2)")
    parser.add_argument(
        "--env",
        action="append",
        metavar="KEY=VALUE",
        help="env option, repeatable (default none: full joint torques, torque_scale=1.0; the gentle regime of "
        "the shipped sweeps is torque_scale=0.01)",
    )
    parser.add_argument("--seeds", type=int_arg, default=3, help="seeds 0..n-1 (default 3)")
    parser.add_argument("--iterations", type=int_arg, default=30, help="iterations per seed (default 30: 150 rollouts)")
    parser.add_argument(
        "--samples", type=int_arg, default=5, help="rollouts per iteration N (default 5, guided-DDPG's trajopt_samples)"
    )
    parser.add_argument(
        "--init-std",
        type=float,
        default=0.01,
        help="std of the initial controller as a fraction of the actuator limits (default 0.01: 1.5 N m on the "
        "big joints)",
    )
    parser.add_argument(
        "--init-var",
        type=float,
        default=None,
        help="instead of --init-std: the initial controller's variance in normalized action units (torque_scale "
        "times the limits)",
    )
    parser.add_argument(
        "--l2",
        type=float,
        default=None,
        help="weight of the quadratic point term of the supervisor's cost, 1/m (default "
        "gddpg.gps.cost.SUPERVISOR_L2 = 1000; 0: the paper's cost as printed)",
    )
    parser.add_argument(
        "--reject-factor",
        type=float,
        default=5.0,
        help="reject an update whose samples cost more than this many times the previous ones (default 5; 0: "
        "never, GPS's behaviour)",
    )
    parser.add_argument(
        "--state",
        default="point-velocities",
        choices=("no-wrench", "point-velocities", "full"),
        help="the supervisor's state (default point-velocities, guided-DDPG's; full keeps the wrench, as the paper)",
    )
    parser.add_argument(
        "--fixed-start",
        action="store_true",
        help="reset every rollout of a seed with one seed (one GPS 'condition') instead of a random start in "
        "the env's disc",
    )
    parser.add_argument(
        "--threshold", type=float, default=0.9, help="fraction of an iteration's rollouts seated (default 0.9)"
    )


def run(args: argparse.Namespace) -> int:
    import gddpg
    from gddpg.gps import AssemblyCost, TrajectoryOptimizer
    from gddpg.gps.cost import SUPERVISOR_L2
    from gddpg.gps.trajopt import sample_data
    from gddpg.options import parse_env_options
    from gddpg.sim.cost import ACTION_WEIGHT
    from gddpg.sim.layout import STATE_POINT_ERRORS
    from gddpg.sim.supervisor import STATE_FUNCTIONS, action_std

    for name, v, lo in (("seeds", args.seeds, 1), ("iterations", args.iterations, 1), ("samples", args.samples, 2)):
        if v < lo:
            raise ValueError(f"--{name} must be >= {lo}; got {v}")
    if not 0.0 < args.init_std <= 10.0:
        raise ValueError(f"--init-std must be in (0, 10]; got {args.init_std}")
    if args.init_var is not None and not 0.0 < args.init_var <= 10.0:
        raise ValueError(f"--init-var must be in (0, 10]; got {args.init_var}")
    if args.l2 is not None and not 0.0 <= args.l2 < 1e9:
        raise ValueError(f"--l2 must be in [0, 1e9); got {args.l2}")
    if args.reject_factor != 0.0 and not 1.0 <= args.reject_factor < 1e9:
        raise ValueError(f"--reject-factor must be 0 (off) or in [1, 1e9); got {args.reject_factor}")
    if not 0.0 < args.threshold <= 1.0:
        raise ValueError(f"--threshold must be in (0, 1]; got {args.threshold}")
    env_options = parse_env_options(args.env if args.env else list(DEFAULT_ENV))
    budget = args.iterations * args.samples
    cost_model = AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT, l2=SUPERVISOR_L2 if args.l2 is None else args.l2)
    print(
        f"trajectory optimization alone on {args.task} {env_options}: {args.seeds} seeds x "
        f"{args.iterations} iterations x N = {args.samples},"
        + (
            f" init_var {args.init_var:g} (action units)"
            if args.init_var is not None
            else f" init_std {args.init_std:g} of the limits"
        )
        + f", cost l2 {cost_model.l2:g}, reject_factor {args.reject_factor:g}, state "
        f"{args.state}{', fixed start' if args.fixed_start else ''}"
    )
    reached: list[int | None] = []
    after: list[float | None] = []
    for seed in range(args.seeds):
        env = gddpg.make_env(args.task, **env_options)
        opt = TrajectoryOptimizer(
            env,
            init_std=None if args.init_var is not None else action_std(env, args.init_std),
            init_var=1.0 if args.init_var is None else args.init_var,
            n_samples=args.samples,
            reject_factor=args.reject_factor or None,
            seed=seed,
            cost_model=cost_model,
            state_fn=STATE_FUNCTIONS[args.state],
            reset_seed=1000 + seed if args.fixed_start else None,
        )
        t0, first, unseated = time.perf_counter(), None, []
        for it in range(args.iterations):
            # opt.iterate(), with its samples kept: a rejected update does not store them
            samples = sample_data(opt.env, opt.policy, opt.n_samples, opt.rng, opt.reset_seed, opt.state_fn)
            log = opt.update(samples)
            unseated += [
                {**f, "descent": end_descent(x, END_STEPS)}
                for x, f, ok in zip(samples.X, samples.finals, samples.success, strict=True)
                if not ok
            ]
            if first is None and log.success_rate >= args.threshold:
                first = (it + 1) * args.samples
            print(
                f"seed {seed} iteration {it:3d} rollouts {(it + 1) * args.samples:4d}: cost "
                f"{log.sample_cost:.3f}, seated {log.success_rate:.1f}, step_mult {log.step_mult:.3f}"
                + (f", {log.error}" if log.error else ""),
                flush=True,
            )
        geometry = env.unwrapped.geometry
        env.close()
        reached.append(first)
        rest = [] if first is None else [h.success_rate for h in opt.history[first // args.samples :]]
        after.append(sum(rest) / len(rest) if rest else None)
        mean_all = sum(h.success_rate for h in opt.history) / len(opt.history)
        print(
            f"seed {seed}: {'> ' + str(budget) if first is None else first} rollouts to {args.threshold:g} "
            f"seated, best {max(h.success_rate for h in opt.history):.1f},"
            f" mean seated {mean_all:.2f}, after reaching it "
            f"{'-' if after[-1] is None else f'{after[-1]:.2f}'}, {time.perf_counter() - t0:.0f} s"
        )
        bands = unseated_ends(
            unseated,
            geometry.stages,
            geometry.depth,
            keys=("insertion_depth", "lateral_error", "descent", "contact_force"),
        )
        ends = ", ".join(
            f"{name} {n} (depth {1e3 * m['insertion_depth']:.2f} mm, lateral "
            f"{1e3 * m['lateral_error']:.2f} mm, down {1e3 * m['descent']:.3f} mm in the last {END_STEPS} "
            f"steps, contact {m['contact_force']:.1f} N)"
            if n
            else f"{name} 0"
            for name, n, m in bands
        )
        print(f"seed {seed}: the {len(unseated)} unseated rollouts ended (medians) {ends}")
    print("supervisor_mean_seated_after_threshold " + " ".join("-" if a is None else f"{a:.2f}" for a in after))
    spread = Spread(reached, [budget if r is None else r for r in reached])  # an unreached seed: beyond the budget
    print(f"supervisor_median_rollouts_to_threshold {'> ' if spread.median_beyond else ''}{spread.median:g}")
    return 0
