"""The semi-supervisor on its own: how many rollouts trajectory optimization needs to insert the brick.

Guided-DDPG can learn from its supervisor only what the supervisor can do.
This runs :class:`gddpg.gps.TrajectoryOptimizer` (fitted dynamics, KL-
constrained LQG, the wrench left out of its state as in guided-DDPG) from a
zero-mean controller of variance ``--init-var`` (1.0: the exploration noise
guided-DDPG's supervisor starts from, ``trajopt_noise``), N = 5 rollouts per
iteration, on lego-2x2 in torque mode, for ``--seeds`` seeds. Per seed it
prints each iteration's mean episode cost and the fraction of its rollouts
seated at the end, then the rollouts until that fraction first reaches
``--threshold``. Last line: ``supervisor_median_rollouts_to_threshold <n>``
(``> budget`` where the median seed never got there).
"""

from __future__ import annotations

import argparse
import time

from gddpg.analysis import Spread

DEFAULT_ENV = ("torque_scale=0.01",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="lego-2x2", help="gddpg task (default lego-2x2)")
    parser.add_argument("--env", action="append", metavar="KEY=VALUE", help=f"env option, repeatable (default {' '.join(DEFAULT_ENV)}: the Table I setting)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0..n-1 (default 3)")
    parser.add_argument("--iterations", type=int, default=30, help="iterations per seed (default 30: 150 rollouts)")
    parser.add_argument("--samples", type=int, default=5, help="rollouts per iteration N (default 5, guided-DDPG's trajopt_samples)")
    parser.add_argument("--init-var", type=float, default=1.0, help="variance of the initial controller, normalized action units (default 1.0)")
    parser.add_argument("--threshold", type=float, default=0.9, help="fraction of an iteration's rollouts seated (default 0.9)")


def run(args: argparse.Namespace) -> int:
    import gddpg
    from gddpg.gps import TrajectoryOptimizer, state_without_wrench
    from gddpg.train_cli import parse_env_options

    for name, v, lo in (("seeds", args.seeds, 1), ("iterations", args.iterations, 1), ("samples", args.samples, 2)):
        if v < lo:
            raise ValueError(f"--{name} must be >= {lo}; got {v}")
    if not 0.0 < args.init_var <= 10.0:
        raise ValueError(f"--init-var must be in (0, 10]; got {args.init_var}")
    if not 0.0 < args.threshold <= 1.0:
        raise ValueError(f"--threshold must be in (0, 1]; got {args.threshold}")
    env_options = parse_env_options(args.env if args.env else list(DEFAULT_ENV))
    budget = args.iterations * args.samples
    print(f"trajectory optimization alone on {args.task} {env_options}: {args.seeds} seeds x {args.iterations} iterations x N = {args.samples}, init_var {args.init_var}")
    reached: list[int | None] = []
    for seed in range(args.seeds):
        env = gddpg.make_env(args.task, **env_options)
        opt = TrajectoryOptimizer(env, init_var=args.init_var, n_samples=args.samples, seed=seed, state_fn=state_without_wrench)
        t0, first = time.perf_counter(), None
        for it in range(args.iterations):
            log = opt.iterate()
            if first is None and log.success_rate >= args.threshold:
                first = (it + 1) * args.samples
            print(
                f"seed {seed} iteration {it:3d} rollouts {(it + 1) * args.samples:4d}: cost {log.sample_cost:.3f}, seated {log.success_rate:.1f}" + (f", {log.error}" if log.error else ""), flush=True
            )
        env.close()
        reached.append(first)
        print(
            f"seed {seed}: {'> ' + str(budget) if first is None else first} rollouts to {args.threshold:g} seated, best {max(h.success_rate for h in opt.history):.1f}, {time.perf_counter() - t0:.0f} s"
        )
    spread = Spread(reached, [budget if r is None else r for r in reached])  # an unreached seed: beyond the budget
    print(f"supervisor_median_rollouts_to_threshold {'> ' if spread.median_beyond else ''}{spread.median:g}")
    return 0
