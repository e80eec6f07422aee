"""Cost of one gradient update of each algorithm at its default config, timed side by side.

Why a TD3 or SAC run takes longer per rollout than a DDPG run on the same
machine: every algorithm does one update per env step, but their defaults
differ (TD3 and SAC: rlkit's batch of 256 and twin critics; DDPG and
guided-DDPG: the paper's N_dd = 64). Each learner updates on the same random
transitions at lego-2x2's torque-mode sizes (obs 30, action 6), in
alternation, ``--repeats`` times; guided-DDPG's update includes its R_1
supervision batch (N_to = 64, eqs. 15-16). Last line: ``td3_over_ddpg <ratio>``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from gddpg.options import int_arg
from gddpg.rl.buffer import Batch

ALGOS = ("ddpg", "guided-ddpg", "td3", "sac")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--algos", default=",".join(ALGOS), help=f"comma-separated, of {', '.join(ALGOS)} (default all)"
    )
    parser.add_argument("--updates", type=int_arg, default=200, help="updates per timed repeat (default 200)")
    parser.add_argument(
        "--repeats", type=int_arg, default=5, help="timed repeats per algorithm, alternating (default 5)"
    )
    parser.add_argument(
        "--threads", type=int_arg, default=1, help="torch CPU threads (default 1, as each sweep run has)"
    )
    parser.add_argument("--obs-dim", type=int_arg, default=30, help="observation size (default 30, lego-2x2)")
    parser.add_argument("--act-dim", type=int_arg, default=6, help="action size (default 6, lego-2x2 torque mode)")


def _batch(n: int, obs_dim: int, act_dim: int, g: torch.Generator) -> Batch:
    return Batch(
        torch.randn(n, obs_dim, generator=g),
        torch.rand(n, act_dim, generator=g) * 2 - 1,
        -0.05 * torch.rand(n, generator=g),
        torch.randn(n, obs_dim, generator=g),
        torch.zeros(n),
    )


def _learner(name: str, obs_dim: int, act_dim: int):
    """(config description, a function doing one update) for algorithm ``name`` at its default config."""
    from gddpg.algorithms import get_algorithm

    cls = get_algorithm(name).agent_cls
    agent = cls(obs_dim, act_dim)
    c = agent.config
    g = torch.Generator().manual_seed(0)
    batch = _batch(c.batch_size, obs_dim, act_dim, g)
    what = f"batch {c.batch_size}, hidden {c.hidden_sizes}"
    if name == "guided-ddpg":
        sup = (
            torch.randn(c.supervision_batch, obs_dim, generator=g),
            torch.rand(c.supervision_batch, act_dim, generator=g) * 2 - 1,
            -2 * torch.rand(c.supervision_batch, generator=g),
        )
        return f"{what}, + N_to {c.supervision_batch}", lambda: agent.update(batch, sup, 0.5)
    return what, lambda: agent.update(batch)


def run(args: argparse.Namespace) -> int:
    names = [a for a in args.algos.split(",") if a]
    for a in names:
        if a not in ALGOS:
            raise ValueError(f"--algos: {a!r} is not one of {', '.join(ALGOS)}")
    for name, v in (
        ("updates", args.updates),
        ("repeats", args.repeats),
        ("threads", args.threads),
        ("obs-dim", args.obs_dim),
        ("act-dim", args.act_dim),
    ):
        if v < 1:
            raise ValueError(f"--{name} must be >= 1; got {v}")
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    learners = {a: _learner(a, args.obs_dim, args.act_dim) for a in names}
    print(
        f"ms per gradient update at each default config, CPU, {torch.get_num_threads()} torch thread(s), "
        f"torch {torch.__version__}, {args.repeats} x {args.updates} updates each"
    )
    for _, step in learners.values():  # warm-up: allocator, first-call overheads
        for _ in range(20):
            step()
    ms: dict[str, list[float]] = {a: [] for a in names}
    for _ in range(args.repeats):
        for a, (_, step) in learners.items():
            t0 = time.perf_counter()
            for _ in range(args.updates):
                step()
            ms[a].append(1e3 * (time.perf_counter() - t0) / args.updates)
    med = {a: statistics.median(v) for a, v in ms.items()}
    for a, (what, _) in learners.items():
        rel = f"  x{med[a] / med['ddpg']:.2f} of ddpg" if "ddpg" in med else ""
        print(f"{a:12s} {med[a]:7.2f} ms/update{rel}  ({what})")
    if "ddpg" in med and "td3" in med:
        print(f"td3_over_ddpg {med['td3'] / med['ddpg']:.2f}")
    return 0
