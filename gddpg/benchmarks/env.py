"""``gddpg bench env``: what the env costs on top of MuJoCo itself.

Plays the scripted insertion on lego-2x2 once to record its actions, then
times, alternately and in the same process: (a) ``env.step`` over those
actions, (b) the bare loop ``data.ctrl = a; mj_step(model, data, nstep)``
from the same initial states, so both integrate the same trajectories and
contacts. Prints control steps/s, physics steps/s and the ratio of the env's
cost per physics step to raw ``mj_step`` (median over repeats).
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from gddpg.options import int_arg
from gddpg.sim.env import AssemblyEnv
from gddpg.sim.scripted import ScriptedInsertion


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="lego-2x2")
    parser.add_argument("--action-mode", default="torque", choices=["torque", "cartesian"])
    parser.add_argument("--episodes", type=int_arg, default=4, help="recorded episodes per repeat (>= 1)")
    parser.add_argument("--repeats", type=int_arg, default=5, help="alternating timing repeats (>= 1)")


def _record(env: AssemblyEnv, episodes: int) -> list[tuple[np.ndarray, list[np.ndarray]]]:
    policy = ScriptedInsertion(env)
    recorded = []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        qpos, actions = env.data.qpos.copy(), []
        for _ in range(env.horizon):
            actions.append(policy(obs))
            obs, *_ = env.step(actions[-1])
        recorded.append((qpos, actions))
    return recorded


def _time_env(env: AssemblyEnv, recorded) -> float:
    total = 0.0
    for seed, (_, actions) in enumerate(recorded):
        env.reset(seed=seed)
        start = time.perf_counter()
        for a in actions:
            env.step(a)
        total += time.perf_counter() - start
    return total


def _time_raw(env: AssemblyEnv, recorded) -> float:
    m, d, n = env.model, env.data, env.n_substeps
    total = 0.0
    for seed, (qpos, actions) in enumerate(recorded):
        env.reset(seed=seed)  # same mocap (hole) pose as the env run
        d.qpos[:], d.qvel[:] = qpos, 0.0
        mujoco.mj_forward(m, d)
        start = time.perf_counter()
        for a in actions:
            d.ctrl[:] = a
            mujoco.mj_step(m, d, nstep=n)
        total += time.perf_counter() - start
    return total


def run(args: argparse.Namespace) -> int:
    if args.episodes < 1 or args.repeats < 1:
        raise ValueError("--episodes and --repeats must be >= 1")
    if args.action_mode != "torque":
        raise ValueError(
            "--action-mode: the overhead ratio is defined for torque mode (cartesian runs a controller "
            "between substeps)"
        )
    env = AssemblyEnv(args.task, action_mode=args.action_mode)
    recorded = _record(env, args.episodes)
    ctrl_steps = sum(len(a) for _, a in recorded)
    phys_steps = ctrl_steps * env.n_substeps
    env_times, raw_times = [], []
    for _ in range(args.repeats):
        env_times.append(_time_env(env, recorded))
        raw_times.append(_time_raw(env, recorded))
    t_env, t_raw = statistics.median(env_times), statistics.median(raw_times)
    print(
        f"task {args.task}, {args.action_mode} mode: {env.n_substeps} physics steps of "
        f"{env.timestep * 1e3:g} ms per control step"
    )
    print(f"env:  {ctrl_steps / t_env:10.0f} control steps/s  {phys_steps / t_env:10.0f} physics steps/s")
    print(
        f"raw:  {ctrl_steps / t_raw:10.0f} control steps/s  {phys_steps / t_raw:10.0f} physics steps/s (mj_step alone)"
    )
    print(f"overhead_ratio {t_env / t_raw:.3f}")
    return 0
