"""``python -m gddpg bench gps``: time the semi-supervisor's pieces at the assembly task's dimensions.

Samples real rollouts of lego-2x2 (state 27, action 6 in torque mode or 3 in
cartesian, T = the task horizon) from a random linear-Gaussian controller,
then times, each as the median of ``--repeat`` runs:

* one LQG backward pass (:func:`gddpg.gps.lqr` with a previous controller, fixed eta);
* one dual search on eta (:func:`gddpg.gps.constrained_update`, KL target 0.2 T);
* one GMM prior refit on the last 20 trajectories (:meth:`gddpg.gps.DynamicsPrior.update`)
  and one :func:`gddpg.gps.fit_dynamics` of N samples with that prior.

The last line is the headline: the time of one whole trajectory update
(prior refit + fit + dual search) in ms.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gddpg.options import int_arg


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--action-mode",
        choices=("torque", "cartesian"),
        default="torque",
        help="action space (torque: dU=6, the paper's simulation)",
    )
    parser.add_argument("--horizon", type=int_arg, default=100, help="T, control steps per episode (env default 100)")
    parser.add_argument("--samples", type=int_arg, default=5, help="N, rollouts per iteration fed to fit_dynamics")
    parser.add_argument(
        "--prior-trajectories", type=int_arg, default=20, help="trajectories in the GMM prior's buffer (reference: 20)"
    )
    parser.add_argument("--repeat", type=int_arg, default=5, help="timed repetitions (median reported)")
    parser.add_argument("--seed", type=int_arg, default=0)


def _median_ms(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), out


def run(args: argparse.Namespace) -> int:
    import gddpg
    from gddpg.gps import (
        AssemblyCost,
        DynamicsPrior,
        LinearGaussianPolicy,
        constrained_update,
        fit_dynamics,
        lqr,
        sample_data,
    )
    from gddpg.sim.cost import ACTION_WEIGHT
    from gddpg.sim.layout import STATE_POINT_ERRORS

    for name, lo in (("horizon", 1), ("samples", 2), ("prior_trajectories", 1), ("repeat", 1)):
        if getattr(args, name) < lo:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= {lo}; got {getattr(args, name)}")
    env = gddpg.make_env("lego-2x2", action_mode=args.action_mode, horizon=args.horizon)
    T, dU = args.horizon, env.action_space.shape[0]
    dX = env.unwrapped.state_dim
    var = 1e-5 if args.action_mode == "torque" else 0.04
    policy = LinearGaussianPolicy.constant(T, dX, dU, var)
    rng = np.random.default_rng(args.seed)
    n_total = max(args.prior_trajectories, args.samples)
    t0 = time.perf_counter()
    s = sample_data(env, policy, n_total, rng)
    sample_s = time.perf_counter() - t0
    X, U = s.X[-args.samples :], s.U[-args.samples :]
    print(
        f"lego-2x2 {args.action_mode}: T={T} dX={dX} dU={dU} N={args.samples}; sampled {n_total} rollouts "
        f"in {sample_s:.2f} s ({n_total * T / sample_s:.0f} steps/s)"
    )

    prior = DynamicsPrior(max_trajectories=args.prior_trajectories)
    prior.update(s.X[:-1], s.U[:-1])  # warm: the mixture exists, as in every iteration after the first

    def refit():
        prior.update(s.X[-1:], s.U[-1:])

    gmm_ms, _ = _median_ms(refit, args.repeat)
    fit_ms, dyn = _median_ms(lambda: fit_dynamics(X, U, prior), args.repeat)
    cost_model = AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT)
    cost = cost_model.expand(X, U)
    expand_ms, _ = _median_ms(lambda: cost_model.expand(X, U), args.repeat)
    bwd_ms, _ = _median_ms(lambda: lqr(dyn, cost, policy, eta=1e-2), args.repeat)
    res = constrained_update(dyn, cost, policy, 0.2 * T)
    dual_ms, _ = _median_ms(lambda: constrained_update(dyn, cost, policy, 0.2 * T), args.repeat)
    print(
        f"GMM prior refit ({prior.X.shape[0]} trajectories, {prior.gmm.n_clusters} clusters, "
        f"D={2 * dX + dU}): {gmm_ms:.1f} ms"
    )
    print(f"fit_dynamics with the GMM prior: {fit_ms:.1f} ms ({fit_ms / T:.3f} ms per step)")
    print(f"cost expansion (AssemblyCost.expand): {expand_ms:.1f} ms")
    print(f"backward pass (lqr with prev_policy): {bwd_ms:.2f} ms ({1e3 * bwd_ms / T:.1f} us per step)")
    print(
        f"dual search (constrained_update): {dual_ms:.1f} ms, {res.iterations} iterations, eta "
        f"{res.eta:.3e}, KL {res.kl:.2f} / target {res.kl_target:.2f}"
    )
    print(f"trajectory_update_ms {gmm_ms + fit_ms + expand_ms + dual_ms:.1f}")
    return 0
