"""``gddpg bench actor``: how far guided-DDPG's actor moves from the supervisor in its first rollout.

Runs the supervisor's stages of guided-DDPG's first epoch (Alg. 1 lines 4-11:
R_1 and R_2 filled), then measures, from the same episode start:

- the supervisor's actions in R_1 (|a| percentiles, normalized units);
- the untrained actor's rollout, deterministic and with its exploration noise;
- an actor trained by eq. (16)'s supervision term alone (behaviour cloning on
  R_1, no critic), after ``--bc-steps``: its R_1 loss and its own rollout;
- the real first actor rollout (Alg. 1 lines 13-21, eqs. 15-16 at every
  step, w_to = 1), every 15 steps: the largest |u| so far, the part's peak
  speed and the supervision loss.

Last line: ``actor_action_growth X``, the largest |u| of the first rollout's
last step over the supervisor's median |a|: how far the deterministic policy
gradient moves the actor outside R_1's action scale while eq. (16) holds it at
R_1's states (``--set supervisor_action_bound=0`` is the paper as printed; the
documentation's bounded-actor page has the measurements).
"""

from __future__ import annotations

import argparse
import copy

import numpy as np
import torch

from gddpg.options import int_arg, parse_env_options, parse_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="lego-2x2")
    parser.add_argument("--seed", type=int_arg, default=0)
    parser.add_argument(
        "--bc-steps",
        type=int_arg,
        default=3000,
        help="Adam steps of the behaviour-cloning-only actor (>= 1; default 3000)",
    )
    parser.add_argument(
        "--env",
        action="append",
        metavar="KEY=VALUE",
        default=None,
        help="env option (default: none, the headline setting; repeatable)",
    )
    parser.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        default=None,
        help="guided-DDPG option, e.g. supervisor_action_bound=1 (default: none, GuidedDDPGConfig's defaults; "
        "repeatable)",
    )


def _rollout(trainer, agent, noise: bool) -> dict[str, float]:
    """One episode of ``agent`` from the first actor rollout's start; no updates."""
    from gddpg.rl.episodes import episode_seed

    env, sc = trainer.env, trainer.scaling
    obs, info = env.reset(seed=episode_seed(trainer.train_config.seed, 0, trainer.rollout))
    agent.reset()
    largest, done = 0.0, False
    while not done:
        a = agent.act(sc.obs(obs), deterministic=not noise)
        largest = max(largest, float(np.abs(a).max()))
        obs, _, term, trunc, info = env.step(sc.action(a))
        done = term or trunc
    return {
        "peak_speed": info["peak_speed"],
        "peak_force": info["peak_force"],
        "max_u": largest,
        "seated": bool(info.get("success")),
    }


def _fmt(r: dict[str, float]) -> str:
    return (
        f"peak speed {r['peak_speed']:.3f} m/s, peak force {r['peak_force']:.0f} N, max |u| {r['max_u']:.3f}, "
        f"seated {r['seated']}"
    )


def run(args: argparse.Namespace) -> int:
    from gddpg.algorithms import make_trainer
    from gddpg.guided import GuidedDDPGConfig, actor_supervision_loss
    from gddpg.rl.config import TrainConfig
    from gddpg.rl.episodes import episode_seed

    if args.bc_steps < 1:
        raise ValueError(f"--bc-steps must be an integer >= 1; got {args.bc_steps}")
    env_options = parse_env_options(args.env) if args.env else {}
    config = GuidedDDPGConfig().replace(**parse_options(args.set, "--set"))
    trainer = make_trainer(
        "guided-ddpg",
        args.task,
        config,
        TrainConfig(rollouts=0, seed=args.seed, eval_every=0, progress=False),
        env_options,
        None,
    )
    while trainer.schedule.stage != "ddpg":  # the supervisor's stages of epoch 0
        trainer.run_rollout()
        trainer.rollout += 1
    n = len(trainer.r1)
    obs, act = trainer.r1.obs[:n], trainer.r1.act[:n]
    sup = np.percentile(act.abs().numpy(), [50, 95, 100])
    print(
        f"guided-DDPG on {args.task}, env {env_options or 'defaults'}, seed {args.seed}: after the "
        f"supervisor's {trainer.rollout} rollouts, R_1 {n}, R_2 {len(trainer.buffer)}"
    )
    print(f"supervisor's actions in R_1, |a| (normalized): median {sup[0]:.4f}, 95 % {sup[1]:.4f}, max {sup[2]:.4f}")
    print(f"the actor's range per joint: {[round(float(b), 4) for b in trainer.agent.actor.bound]}")
    agent = trainer.agent
    print(f"untrained actor, deterministic:      {_fmt(_rollout(trainer, agent, False))}")
    print(f"untrained actor, exploration noise:  {_fmt(_rollout(trainer, agent, True))}")

    clone = copy.deepcopy(agent)  # eq. (16)'s second term alone, at the actor's learning rate
    opt = torch.optim.Adam(clone.actor.parameters(), lr=config.actor_lr)
    g = torch.Generator().manual_seed(args.seed)
    for _ in range(args.bc_steps):
        idx = torch.randint(0, n, (config.supervision_batch,), generator=g)
        loss = actor_supervision_loss(clone.actor(obs[idx]), act[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        bc = actor_supervision_loss(clone.actor(obs), act).item()
    print(f"behaviour cloning only, {args.bc_steps} steps (R_1 loss {bc:.5f}): {_fmt(_rollout(trainer, clone, False))}")

    # the real first actor rollout: an update of eqs. (15)-(16) after every env step
    env, sc = trainer.env, trainer.scaling
    o, info = env.reset(seed=episode_seed(args.seed, 0, trainer.rollout))
    agent.reset()
    o, done, t, largest = sc.obs(o), False, 0, 0.0
    print(
        f"{'step':>5s} {'max |u|':>8s} {'peak speed':>11s} {'|u-a|^2 on R_1':>15s}  (max |u| counts the "
        "exploration noise)"
    )
    while not done:
        a = agent.act(o)
        largest = max(largest, float(np.abs(a).max()))
        nxt, r, term, trunc, info = env.step(sc.action(a))
        o2 = sc.obs(nxt)
        trainer.buffer.add(o, a, r, o2, term, trunc)
        out = trainer.update_agent(1.0)  # w_to = c / (c + 0) at N_roll = 0 (Alg. 1 line 15)
        done, o = term or trunc, o2
        if t % 15 == 0 or done:
            print(f"{t:5d} {largest:8.4f} {info['peak_speed']:9.3f} m/s {out['actor_supervision'].item():15.5f}")
        t += 1
    print(f"actor_action_growth {float(np.abs(a).max()) / sup[0]:.1f}")
    return 0
