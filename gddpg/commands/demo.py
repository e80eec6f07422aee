"""``make demo`` / ``gddpg demo``: train guided-DDPG on lego-2x2 for a few minutes, and show it.

Default (``gddpg demo``): trains ``--algo`` (guided-DDPG) on lego-2x2 until
consistent success (:data:`CONSISTENT` evaluations in a row at >= 0.9, one
every 20 rollouts) or ``--rollouts`` rollouts, whichever comes first, with a
CSV log and checkpoints in ``--out``, prints
the deterministic evaluation success rate of the final policy and of the best
evaluated one (``best.pt``: these learners are unstable), writes the
learning-curve plot (``learning_curve.png``) and the meshcat replay of one
evaluation episode of the best policy (``replay.html``), and plays that
episode in the live viewer, printing its URL.

``gddpg demo --scripted``: the physics yardstick instead, a scripted
insertion that knows the true hole (aligns above it, descends at 2 mm/s):
per episode whether the brick was seated, the final depth, the peak contact
force and the deepest contact penetration, plus the trace of the first
episode (CSV and a plot of depth and wrist force).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from gddpg.options import int_arg, out_path
from gddpg.presets import DEFAULT_PRESET, get_preset
from gddpg.sim.env import AssemblyEnv
from gddpg.sim.scripted import ScriptedInsertion, record_episode, run_episode

DEMO_ROLLOUTS = 400  # the budget's cap: training stops before it at consistent success
CONSISTENT = 2  # evaluations in a row (10 episodes each, every 20 rollouts) at >= 0.9 that end the demo's training
EVAL_EVERY = 20
DEMO_PRESET = (
    "demo-cartesian"  # its env options and guided-DDPG's options for cartesian velocities (docs/settings/demo.md)
)
DEMO_ACTION_MODE = get_preset(DEMO_PRESET).env_options["action_mode"]
DEMO_VARIANT = "guided-ddpg"  # both guidances, gddpg's defaults; the Fig. 5 results page compares the variants


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=out_path, default=Path("runs/demo"), help="output folder")
    parser.add_argument(
        "--scripted", action="store_true", help="run the scripted insertion (physics yardstick) instead of training"
    )
    parser.add_argument("--algo", default="guided-ddpg", help="algorithm to train (default guided-ddpg)")
    parser.add_argument(
        "--variant",
        default=DEMO_VARIANT,
        help=f"guided-DDPG supervision variant, one of gddpg.guided.VARIANTS (default {DEMO_VARIANT})",
    )
    parser.add_argument(
        "--rollouts", type=int_arg, default=DEMO_ROLLOUTS, help=f"most training rollouts (default {DEMO_ROLLOUTS})"
    )
    parser.add_argument(
        "--until-consistent",
        action=argparse.BooleanOptionalAction,
        default=True,
        help=f"stop training once {CONSISTENT} evaluations in a row reach 0.9 success (default on; off: train "
        "all --rollouts)",
    )
    parser.add_argument("--seed", type=int_arg, default=0)
    parser.add_argument(
        "--episodes", type=int_arg, default=5, help="scripted episodes, or evaluation episodes x4 when training (>= 1)"
    )
    parser.add_argument("--clearance", type=float, default=1e-4, help="m, in [0, 0.002]")
    parser.add_argument(
        "--action-mode",
        default=None,
        choices=["torque", "cartesian"],
        help=f"default: torque for --scripted, {DEMO_ACTION_MODE} for training",
    )
    parser.add_argument(
        "--live",
        choices=["on", "off"],
        default=None,
        help="live meshcat view of one episode (the replay HTML is written either way); default on when meshcat "
        "can be imported; on without meshcat is an error",
    )
    parser.add_argument("--live-speed", type=float, default=1.0, help="live view speed, x real time, in [0.01, 100]")
    parser.add_argument(
        "--live-hold", type=float, default=0.0, help="seconds to keep the live view up after the episode, >= 0"
    )


def run(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1; got {args.episodes}")
    if args.live == "on":  # asked for: fail now, not after minutes of training
        from gddpg.commands.replay import require_meshcat

        require_meshcat("--live on")
    args.live = args.live or "on"
    args.out.mkdir(parents=True, exist_ok=True)
    return run_scripted(args) if args.scripted else run_training(args)


def run_training(args: argparse.Namespace) -> int:
    """Train, evaluate, plot, replay (see the module docstring)."""
    from gddpg.algorithms import configure, load_agent, make_trainer, resolve
    from gddpg.experiments.plots import plot_learning_curves
    from gddpg.rl.config import TrainConfig
    from gddpg.rl.episodes import episode_seed, evaluate_policy
    from gddpg.rl.scaling import policy_fn

    if args.rollouts < 1:
        raise ValueError(f"--rollouts must be >= 1; got {args.rollouts}")
    mode = args.action_mode or DEMO_ACTION_MODE
    env_options = {"action_mode": mode, "clearance": args.clearance}
    preset = DEMO_PRESET if mode == DEMO_ACTION_MODE else DEFAULT_PRESET  # torque mode: the defaults, set for torques
    train = TrainConfig(
        rollouts=args.rollouts,
        seed=args.seed,
        eval_every=EVAL_EVERY,
        eval_episodes=10,
        checkpoint_every=50,
        progress=False,
        preset=preset,
    )
    run_dir = args.out / f"{args.algo}_{mode}"
    until = f"until {CONSISTENT} evaluations in a row reach 0.9, at most " if args.until_consistent else ""
    print(
        f"training {args.algo} on lego-2x2 ({mode} mode, clearance {args.clearance * 1e3:g} mm, preset "
        f"{preset}) {until}{args.rollouts} rollouts -> {run_dir}"
    )
    overrides: dict = {}
    if args.algo == "guided-ddpg":
        from gddpg.guided import VARIANTS

        if args.variant not in VARIANTS:
            raise ValueError(f"--variant must be one of {', '.join(VARIANTS)}; got {args.variant!r}")
        overrides = resolve(args.variant)[1]
        print(f"variant {args.variant}: {overrides or 'both guidances (eq. 15 as a lower bound, eq. 16)'}")
    config, env_options = configure(args.algo, train.preset, overrides, env_options)
    trainer = make_trainer(args.algo, "lego-2x2", config, train, env_options, run_dir)
    train_until_consistent(trainer, args.rollouts, args.until_consistent)
    mean_return, success = trainer.evaluate(4 * args.episodes)
    print(
        f"final policy, {4 * args.episodes} deterministic episodes: success rate {success:.2f}, mean "
        f"return {mean_return:.3f}"
    )
    agent, scaling, replay_index = trainer.agent, trainer.scaling, 0
    if trainer.best is not None and (run_dir / "best.pt").exists():
        agent, scaling, info = load_agent(run_dir / "best.pt")
        finals: list[dict] = []
        best_return, best_success = evaluate_policy(
            agent, trainer.eval_env, scaling, 4 * args.episodes, args.seed, final_infos=finals
        )
        print(
            f"best evaluated policy (rollout {info['counters']['rollout']}, best.pt): success rate "
            f"{best_success:.2f}, mean return {best_return:.3f}"
        )
        # show a seated episode when there is one: the first evaluation episode this policy seats
        replay_index = next((i for i, f in enumerate(finals) if f.get("success")), 0)
    label = f"{args.algo} ({args.variant})" if args.algo == "guided-ddpg" else args.algo
    ax = plot_learning_curves({label: [run_dir]}, metric="eval_success")
    ax.set_title(f"{label} on lego-2x2, {mode} mode")
    ax.figure.savefig(args.out / "learning_curve.png", dpi=120)
    print(f"wrote {args.out / 'learning_curve.png'}")
    env = AssemblyEnv("lego-2x2", **env_options)
    print(f"replaying evaluation episode {replay_index}")
    _live_and_replay(env, policy_fn(agent, scaling), args, seed=episode_seed(args.seed, 1, replay_index))
    return 0


def train_until_consistent(trainer, rollouts: int, until_consistent: bool) -> None:
    """Train ``trainer`` one evaluation period at a time, up to ``rollouts``; with ``until_consistent``, stop after
    :data:`CONSISTENT` evaluations in a row at >= 0.9 success. One progress bar over the whole budget."""
    import dataclasses

    from tqdm import tqdm

    streak = 0
    with tqdm(total=rollouts, initial=trainer.rollout, desc="demo training", unit="rollout") as bar:
        while trainer.rollout < rollouts:
            trainer.train_config = dataclasses.replace(
                trainer.train_config, rollouts=min(rollouts, trainer.rollout + EVAL_EVERY)
            )
            rows = trainer.train()  # ends on an evaluation (every EVAL_EVERY rollouts, and at the end)
            bar.update(len(rows))
            success = rows[-1]["eval_success"] if rows else 0.0
            bar.set_postfix({"eval": f"{success:.1f}"})
            streak = streak + 1 if success >= 0.9 else 0
            if until_consistent and streak >= CONSISTENT:
                bar.write(
                    f"consistent success at rollout {trainer.rollout}: {CONSISTENT} evaluations in a row at >= 0.9"
                )
                return


def run_scripted(args: argparse.Namespace) -> int:
    """The scripted insertion report (see the module docstring)."""
    args.action_mode = args.action_mode or "torque"
    env = AssemblyEnv(
        "lego-2x2", clearance=args.clearance, action_mode=args.action_mode, horizon=250, substep_diagnostics=True
    )
    policy = ScriptedInsertion(env)
    print(
        f"scripted insertion: lego-2x2, clearance {args.clearance * 1e3:g} mm, {args.action_mode} mode, "
        f"{args.episodes} episodes"
    )
    print(f"{'seed':>4} {'seated':>6} {'depth mm':>9} {'peak force N':>12} {'max penetration um':>18}")
    seated = 0
    for seed in range(args.episodes):
        r = run_episode(env, policy, seed=seed)
        seated += r.success
        print(
            f"{seed:>4} {('yes' if r.success else 'no'):>6} {r.insertion_depth * 1e3:9.3f} "
            f"{r.peak_force:12.2f} {r.max_penetration * 1e6:18.2f}"
        )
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
    from gddpg.experiments.plots import plot_insertion_trace

    fig = plot_insertion_trace(trace, f"scripted insertion, clearance {args.clearance * 1e3:g} mm")
    fig.savefig(args.out / "scripted_trace.png", dpi=120)
    print(f"wrote {csv_path} and {args.out / 'scripted_trace.png'}")
    _live_and_replay(env, policy, args)
    return 0 if seated == args.episodes else 1


def _live_and_replay(env: AssemblyEnv, policy, args: argparse.Namespace, seed: int = 0) -> None:
    """Play one episode of ``policy`` live in the browser (meshcat) and write its HTML replay."""
    import time

    from gddpg.commands.replay import require_meshcat
    from gddpg.viz import LiveView

    try:
        require_meshcat("the live view and the replay")
    except ValueError as e:
        print(f"{e}: no live view or replay")
        return
    if args.live_hold < 0:
        raise ValueError(f"--live-hold must be >= 0 seconds; got {args.live_hold}")
    on = args.live == "on"
    live = LiveView(env, enabled=on, realtime=on, speed=args.live_speed, record=True)
    try:
        if live.url:
            print(
                f"live view: {live.url}  (open it in a browser; the insertion plays at {args.live_speed:g}x real time)"
            )
        obs, info = live.reset(seed=seed)
        if hasattr(policy, "reset"):
            policy.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, info = live.step(policy(obs))
            done = terminated or truncated
        live.refresh()
        print(f"replayed episode: seated {info['success']}, depth {info['insertion_depth'] * 1e3:.2f} mm")
        replay = live.recording.save_html(args.out / "replay.html")
        print(f"wrote {replay} ({live.recording.n_frames} frames; self-contained, opens offline by double-click)")
        if live.url and args.live_hold > 0:
            time.sleep(args.live_hold)
    finally:
        live.close()
