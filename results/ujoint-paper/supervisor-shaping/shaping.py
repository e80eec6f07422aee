"""Trajectory optimization alone on the U-joint, with its cost shaped three ways (README beside this file).

Runs :class:`gddpg.gps.TrajectoryOptimizer` as ``python -m gddpg bench supervisor --task ujoint`` does
(N = 5, init_std 0.01 of the limits, l2 = 1000, reject factor 5, the point-velocities state) for one seed,
and prints per iteration the mean cost and fraction seated, then per rollout where its part ended (depth
below the opening, mm; x and y error, mm), where it first reached the first match (x, y error and the control
step) and where it reached 7.5 mm, just above the second match (y error and step). The shaping, all of it off
by default (the bench's cost):

- ``--lateral-weight w``: the point errors' x and y are multiplied by w inside the cost (GPS's per-dimension
  point weights), so that lateral error costs w times a vertical one;
- ``--velocity-weight v``: plus 1/2 v |v_p|^2 on the cost points' velocities (state 21:30), to slow the approach;
- ``--horizon h``: the env's horizon (default the task's 150 steps, 6 s).

and, to keep what it finds, ``--reject-factor`` (the bench's 5) and ``--samples`` N (the bench's 5).

    python results/ujoint-paper/supervisor-shaping/shaping.py --seed 0 --lateral-weight 10 > lat10-s0.log
"""

import argparse
import dataclasses
import time

import numpy as np

import gddpg
from gddpg.gps import AssemblyCost, TrajectoryOptimizer
from gddpg.gps.cost import SUPERVISOR_L2, QuadraticCost
from gddpg.gps.trajopt import sample_data
from gddpg.sim.cost import ACTION_WEIGHT
from gddpg.sim.layout import STATE_POINT_ERRORS
from gddpg.sim.supervisor import STATE_FUNCTIONS, action_std

VELOCITIES = slice(21, 30)  # the cost points' velocities in the point-velocities state


@dataclasses.dataclass(frozen=True)
class ShapedCost(AssemblyCost):
    """AssemblyCost of W e, W = diag(lateral, lateral, 1) per point, plus 1/2 velocity |v_p|^2."""

    lateral: float = 1.0
    velocity: float = 0.0

    def _scales(self, dX: int) -> np.ndarray:
        s = np.ones(dX)
        sl = self.point_slice
        s[sl] = np.tile([self.lateral, self.lateral, 1.0], (sl.stop - sl.start) // 3)
        return s

    def state_cost(self, X):
        X = np.asarray(X, float)
        c = super().state_cost(X * self._scales(X.shape[-1]))
        if self.velocity:
            v = X[..., VELOCITIES]
            c = c + 0.5 * self.velocity * (v * v).sum(-1)
        return c

    def expand(self, X, U):
        X = np.asarray(X, float)
        s = self._scales(X.shape[-1])
        q = super().expand(X * s, U)  # the expansion in the scaled coordinates x' = S x, then back to x
        sz = np.concatenate([s, np.ones(q.C.shape[1] - s.size)])
        C, CT = q.C * sz[None, :, None] * sz[None, None, :], q.C_final * s[:, None] * s[None]
        if self.velocity:
            C[:, VELOCITIES, VELOCITIES] += self.velocity * np.eye(9)
            CT[VELOCITIES, VELOCITIES] += self.velocity * np.eye(9)
        return QuadraticCost(C, q.c * sz[None], q.const, CT, q.c_final * s, q.const_final, q.action_const)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--lateral-weight", type=float, default=1.0)
    p.add_argument("--velocity-weight", type=float, default=0.0)
    p.add_argument("--horizon", type=int, default=None)
    p.add_argument("--reject-factor", type=float, default=5.0, help="redo an update whose samples cost this many times the previous ones (the bench's 5)")
    p.add_argument("--samples", type=int, default=5, help="rollouts per iteration N (the bench's 5)")
    a = p.parse_args()
    env = gddpg.make_env("ujoint", **({} if a.horizon is None else {"horizon": a.horizon}))
    full = env.unwrapped.geometry.depth
    cost = ShapedCost(STATE_POINT_ERRORS, ACTION_WEIGHT, l2=SUPERVISOR_L2, lateral=a.lateral_weight, velocity=a.velocity_weight)
    opt = TrajectoryOptimizer(env, cost, init_std=action_std(env, 0.01), n_samples=a.samples, reject_factor=a.reject_factor, seed=a.seed, state_fn=STATE_FUNCTIONS["point-velocities"])
    t0 = time.time()
    for it in range(a.iterations):
        s = sample_data(opt.env, opt.policy, opt.n_samples, opt.rng, opt.reset_seed, opt.state_fn)
        log = opt.update(s)
        tips = s.X[:, :, 12:21].reshape(s.X.shape[0], s.X.shape[1], 3, 3)[:, :, :2, :]  # the two prong tips' errors
        depth = full - tips[:, :, :, 2].mean(-1)
        ex, ey = tips[:, :, :, 0].mean(-1), tips[:, :, :, 1].mean(-1)
        rows = []
        for n in range(s.X.shape[0]):
            k = np.argmax(depth[n] > -3e-4) if (depth[n] > -3e-4).any() else None
            at = f"{1e3 * ex[n, k]:+.2f},{1e3 * ey[n, k]:+.2f}@{k}" if k is not None else "never"
            k2 = np.argmax(depth[n] > 7.5e-3) if (depth[n] > 7.5e-3).any() else None
            at += f" m2[{1e3 * ey[n, k2]:+.2f}@{k2}]" if k2 is not None else ""
            rows.append(f"d{1e3 * depth[n, -1]:5.1f} x{1e3 * ex[n, -1]:+5.2f} y{1e3 * ey[n, -1]:+5.2f} first[{at}] {'S' if s.success[n] else '-'}")
        print(f"it {it:2d} cost {log.sample_cost:7.3f} seated {log.success_rate:.1f} mult {log.step_mult:.3f} {log.error or ''}\n   " + "\n   ".join(rows), flush=True)
    rates = [h.success_rate for h in opt.history]
    print("time", time.time() - t0, "best", max(rates), "mean", np.mean(rates))


if __name__ == "__main__":
    main()
