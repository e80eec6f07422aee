"""``make demo`` / ``gddpg demo``: a scripted insertion of the 2x2 Lego brick, reported.

The controller knows the true hole (it is the physics yardstick, not a
learned policy): it aligns above the hole and descends at 2 mm/s. The demo
prints, per episode, whether the brick was seated, the final depth, the peak
contact force and the deepest contact penetration, and writes the trace of
the first episode (CSV and a plot of depth and wrist force) to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from gddpg.env import AssemblyEnv
from gddpg.scripted import ScriptedInsertion, record_episode, run_episode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("runs/demo"), help="output folder")
    parser.add_argument("--episodes", type=int, default=5, help="scripted episodes (>= 1)")
    parser.add_argument("--clearance", type=float, default=1e-4, help="m, in [0, 0.002]")
    parser.add_argument("--action-mode", default="torque", choices=["torque", "cartesian"])
    parser.add_argument("--live", choices=["on", "off"], default="on", help="live meshcat view of one scripted insertion (the replay HTML is written either way)")
    parser.add_argument("--live-speed", type=float, default=1.0, help="live view speed, x real time, in [0.01, 100]")
    parser.add_argument("--live-hold", type=float, default=0.0, help="seconds to keep the live view up after the episode, >= 0")


def run(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1; got {args.episodes}")
    args.out.mkdir(parents=True, exist_ok=True)
    env = AssemblyEnv("lego-2x2", clearance=args.clearance, action_mode=args.action_mode, horizon=250, substep_diagnostics=True)
    policy = ScriptedInsertion(env)
    print(f"scripted insertion: lego-2x2, clearance {args.clearance * 1e3:g} mm, {args.action_mode} mode, {args.episodes} episodes")
    print(f"{'seed':>4} {'seated':>6} {'depth mm':>9} {'peak force N':>12} {'max penetration um':>18}")
    seated = 0
    for seed in range(args.episodes):
        r = run_episode(env, policy, seed=seed)
        seated += r.success
        print(f"{seed:>4} {('yes' if r.success else 'no'):>6} {r.insertion_depth * 1e3:9.3f} {r.peak_force:12.2f} {r.max_penetration * 1e6:18.2f}")
    print(f"seated {seated}/{args.episodes}")

    trace = record_episode(env, policy, seed=0)
    csv_path = args.out / "scripted_trace.csv"
    with csv_path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "depth_m", "lateral_m", "fx", "fy", "fz", "tx", "ty", "tz", "contact_force_n", "success"])
        for i in range(len(trace["time"])):
            w.writerow(
                [
                    f"{trace['time'][i]:.3f}",
                    f"{trace['depth'][i]:.6e}",
                    f"{trace['lateral'][i]:.6e}",
                    *(f"{v:.5g}" for v in trace["wrench"][i]),
                    f"{float((trace['contact'][i] ** 2).sum()) ** 0.5:.5g}",
                    int(trace["success"][i]),
                ]
            )
    from gddpg.plots import plot_insertion_trace

    fig = plot_insertion_trace(trace, f"scripted insertion, clearance {args.clearance * 1e3:g} mm")
    fig.savefig(args.out / "scripted_trace.png", dpi=120)
    print(f"wrote {csv_path} and {args.out / 'scripted_trace.png'}")
    _live_and_replay(env, policy, args)
    return 0 if seated == args.episodes else 1


def _live_and_replay(env: AssemblyEnv, policy: ScriptedInsertion, args: argparse.Namespace) -> None:
    """Play one scripted insertion live in the browser (meshcat) and write its HTML replay."""
    import time

    from gddpg.viz import LiveView, meshcat_available

    if not meshcat_available():
        print("meshcat is not installed: no live view or replay (pip install 'gddpg[viz]')")
        return
    if args.live_hold < 0:
        raise ValueError(f"--live-hold must be >= 0 seconds; got {args.live_hold}")
    on = args.live == "on"
    live = LiveView(env, enabled=on, realtime=on, speed=args.live_speed, record=True)
    try:
        if live.url:
            print(f"live view: {live.url}  (open it in a browser; the insertion plays at {args.live_speed:g}x real time)")
        obs, _ = live.reset(seed=0)
        policy.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, _ = live.step(policy(obs))
            done = terminated or truncated
        live.refresh()
        replay = live.recording.save_html(args.out / "replay.html")
        print(f"wrote {replay} ({live.recording.n_frames} frames; self-contained, opens offline by double-click)")
        if live.url and args.live_hold > 0:
            time.sleep(args.live_hold)
    finally:
        live.close()
