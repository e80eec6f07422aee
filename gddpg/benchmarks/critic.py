"""``gddpg bench critic``: what the critic believes about the supervisor's actions, rollout by rollout.

Runs the first epoch of guided-DDPG (the supervisor's stages, then the actor's
rollouts) for one variant and prints, after every actor rollout, on R_1's
samples (s_i, a_i, Q_i^to): the critic at the supervisor's actions Q(s_i, a_i),
the target Q^to, the Monte Carlo value of the same samples (their discounted
returns with the stationary tail Q^to is computed with: the value Q^to estimates), the critic at the actor's own actions
Q(s_i, u(s_i)) and the behaviour-cloning distance ||u(s_i) - a_i||^2; and on R_2 the critic at the
actor's actions. The last line is the headline: the critic's advantage of the
actor's actions over the supervisor's, mean Q(s_i, u(s_i)) - Q(s_i, a_i).
A positive advantage means the critic tells the actor to leave the
supervisor's actions (eq. 15 as printed can do that in the first epoch; the
documentation's Fig. 5 page has the measurement). With the default one-sided
target (eq. 15 as a lower bound, ``guided-ddpg``) the term acts only while
Q(s_i, a_i) < Q^to: the Q(s,a), Q^to and MC columns show on which side of
the true value the critic is.
"""

from __future__ import annotations

import argparse

import torch

from gddpg.options import int_arg, parse_env_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--variant",
        default="critic-regression",
        help="a key of gddpg.guided.VARIANTS (default critic-regression: eq. 15 as printed)",
    )
    parser.add_argument("--task", default="lego-2x2")
    parser.add_argument("--seed", type=int_arg, default=0)
    parser.add_argument(
        "--actor-rollouts",
        type=int_arg,
        default=12,
        help="actor rollouts to follow after the supervisor's stages (>= 1)",
    )
    parser.add_argument(
        "--env",
        action="append",
        metavar="KEY=VALUE",
        default=None,
        help="env option (default: the env's defaults, the paper's regime; repeatable)",
    )


def run(args: argparse.Namespace) -> int:
    from gddpg.algorithms import make_trainer
    from gddpg.gps import supervision_q_values
    from gddpg.guided import VARIANTS, GuidedDDPGConfig
    from gddpg.rl.config import TrainConfig

    if args.variant not in VARIANTS:
        raise ValueError(f"--variant must be one of {', '.join(VARIANTS)}; got {args.variant!r}")
    if args.actor_rollouts < 1:
        raise ValueError(f"--actor-rollouts must be an integer >= 1; got {args.actor_rollouts}")
    config = GuidedDDPGConfig().replace(**VARIANTS[args.variant])
    if not config.trajopt:
        raise ValueError(f"--variant {args.variant} runs no supervisor: R_1 stays empty")
    env = parse_env_options(args.env) if args.env else {}
    trainer = make_trainer(
        "guided-ddpg",
        args.task,
        config,
        TrainConfig(rollouts=0, seed=args.seed, eval_every=0, progress=False),
        env,
        None,
    )
    finals = []  # the final distribution's samples, R_1's (one epoch: R_1 holds exactly these)
    insert = trainer.insert_supervision

    def keep_and_insert(S):
        finals.append(S)
        return insert(S)

    trainer.insert_supervision = keep_and_insert
    print(f"{args.variant} on {args.task}, env {env or 'defaults'}, seed {args.seed}")
    print(
        f"{'rollout':>7s} {'w_to':>6s} {'return':>7s} | R1: {'Q(s,a)':>7s} {'Q^to':>7s} {'MC':>7s} "
        f"{'Q(s,u)':>7s} {'|u-a|^2':>7s} | R2: {'Q(s,u)':>7s}"
    )
    advantage, followed = 0.0, 0
    while followed < args.actor_rollouts:
        row = trainer.run_rollout()
        trainer.rollout += 1
        if row["phase"] != "ddpg":
            continue
        if not len(trainer.r1):
            raise RuntimeError("the first epoch's supervision was skipped (see the log): R_1 is empty")
        mc = supervision_q_values(finals[0], "monte_carlo", discount=config.gamma, stationary_tail=True).mean()
        followed += 1
        agent, n = trainer.agent, len(trainer.r1)
        with torch.no_grad():
            obs, act, q_to = trainer.r1.obs[:n], trainer.r1.act[:n], trainer.r1.q[:n]
            u = agent.actor(obs)
            q_a, q_u = agent.critic(obs, act).mean().item(), agent.critic(obs, u).mean().item()
            b = trainer.buffer.sample(512)
            q_r2 = agent.critic(b.obs, agent.actor(b.obs)).mean().item()
            bc = ((u - act) ** 2).sum(1).mean().item()
        advantage = q_u - q_a
        print(
            f"{trainer.rollout:7d} {row['w_to']:6.3f} {row['return']:7.2f} | R1: {q_a:7.2f} "
            f"{q_to.mean().item():7.2f} {mc:7.2f} {q_u:7.2f} {bc:7.2f} | R2: {q_r2:7.2f}"
        )
    print(f"actor_advantage_over_supervisor {advantage:.3f}")
    return 0
