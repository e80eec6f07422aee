"""``gddpg bench viz``: what the live meshcat viewer costs per control step, on and off.

Plays the scripted insertion once to record its actions, then replays them,
alternating in the same process, through: the bare env ("off"); the
wrapper switched off (``LiveView(enabled=False)``); the live viewer capped
at ``--fps`` (a running server, no browser attached); the live viewer
drawing every step (its full per-frame cost); and recording for an HTML
replay without a viewer. Prints microseconds per control step and the
wall-clock overhead against "off" (best of the repeats, since other
processes share the cores) and the time spent inside the wrapper; the last
line is the capped live viewer's wall-clock ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gddpg.options import int_arg
from gddpg.sim.env import AssemblyEnv
from gddpg.sim.scripted import ScriptedInsertion


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="lego-2x2")
    parser.add_argument("--episodes", type=int_arg, default=3, help="recorded episodes per repeat (>= 1)")
    parser.add_argument("--repeats", type=int_arg, default=7, help="alternating timing repeats (>= 1)")
    parser.add_argument("--fps", type=float, default=25.0, help="frame-rate cap of the live viewer, in (0, 240]")


def _record(env: AssemblyEnv, episodes: int) -> list[list[np.ndarray]]:
    policy = ScriptedInsertion(env)
    recorded = []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        actions = []
        for _ in range(env.horizon):
            actions.append(policy(obs))
            obs, *_ = env.step(actions[-1])
        recorded.append(actions)
    return recorded


def _time(env, recorded) -> float:
    total = 0.0
    for seed, actions in enumerate(recorded):
        start = time.perf_counter()
        env.reset(seed=seed)  # resets count: the wrapper draws a frame there
        for a in actions:
            env.step(a)
        total += time.perf_counter() - start
    return total


def run(args: argparse.Namespace) -> int:
    from gddpg.viz import LiveView, MeshcatViewer

    if args.episodes < 1 or args.repeats < 1:
        raise ValueError("--episodes and --repeats must be >= 1")
    if not 0 < args.fps <= 240:
        raise ValueError(f"--fps must be in (0, 240]; got {args.fps}")
    base = AssemblyEnv(args.task)
    recorded = _record(base, args.episodes)
    steps = sum(len(a) for a in recorded)
    viewer = MeshcatViewer(base.model, base.data)
    try:
        variants = {
            "off (bare env)": base,
            "LiveView(enabled=False)": LiveView(base, enabled=False),
            f"live, fps cap {args.fps:g}": LiveView(base, viewer=viewer, fps=args.fps),
            "live, every step": LiveView(base, viewer=viewer, fps=None),
            "record only (no viewer)": LiveView(base, enabled=False, record=True),
        }
        times: dict[str, list[float]] = {k: [] for k in variants}
        for _ in range(args.repeats):
            for name, env in variants.items():
                times[name].append(_time(env, recorded))
        every = variants["live, every step"]
        capped = variants[f"live, fps cap {args.fps:g}"]
        per_frame_ms = 1e3 * every.viewer_seconds / max(1, every.frames_drawn)
        off = min(times["off (bare env)"])
        print(
            f"task {args.task}: {steps} control steps per repeat ({args.episodes} episodes), best of "
            f"{args.repeats} repeats; server up, no browser attached"
        )
        for name, ts in times.items():
            t = min(ts)  # the least disturbed run: other processes share these cores
            inside = getattr(variants[name], "viewer_seconds", 0.0) / (steps * args.repeats)
            print(
                f"{name:28s} {1e6 * t / steps:9.1f} us/step  wall overhead {100 * (t / off - 1):+6.1f} %  "
                f"in-wrapper viz {1e6 * inside:7.1f} us/step"
            )
        print(
            f"viewer cost per drawn frame: {per_frame_ms:.3f} ms (capture + send; {viewer.frames_dropped} "
            "frames dropped)"
        )
        wall = sum(times[f"live, fps cap {args.fps:g}"])
        print(
            f"capped live viewer: {capped.frames_drawn} frames drawn in {steps * args.repeats} steps "
            f"({capped.frames_drawn / wall:.1f} frames/s of its wall time)"
        )
        print(f"overhead_ratio {min(times[f'live, fps cap {args.fps:g}']) / off:.3f}")
    finally:
        viewer.close()
    return 0
