"""Gradient updates per second: gddpg's DDPG against Stable-Baselines3's DDPG, same run.

Both learners get the same network sizes (actor obs→H→act with tanh, critic
[obs, act]→H→1, ReLU), batch size, CPU device and torch thread count, and a
replay buffer of the same size filled with the same random transitions at
lego-2x2's torque-mode sizes (obs 30, action 6). One "update" is a full
DDPG step: sample a batch, critic step (eq. 2), actor step (eqs. 3-4),
soft target update (eq. 5). The two are timed in alternation, ``--repeats``
times each, and the median rate of each is compared. Time is this process's
CPU time by default (``--clock cpu``; one torch thread, so it is the work
done): on a shared 2-core machine wall time also counts the other
processes' share of the core, which changes between repeats. SB3 is needed for this
benchmark only (it is not a gddpg dependency). Last line: ``ratio <gddpg/SB3>``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from gddpg.options import int_arg


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--batch-size", type=int_arg, default=64, help="minibatch size (default 64, the paper's N_dd)")
    parser.add_argument(
        "--hidden-sizes",
        default="400,300",
        help="hidden widths of actor and critic (default 400,300: DDPG's and SB3 DDPG's default)",
    )
    parser.add_argument("--updates", type=int_arg, default=1000, help="updates per timed repeat (default 1000)")
    parser.add_argument("--repeats", type=int_arg, default=5, help="timed repeats per learner, alternating (default 5)")
    parser.add_argument("--threads", type=int_arg, default=1, help="torch CPU threads for both (default 1)")
    parser.add_argument(
        "--buffer", type=int_arg, default=100_000, help="transitions in each replay buffer (default 100000)"
    )
    parser.add_argument(
        "--clock",
        choices=("cpu", "wall"),
        default="cpu",
        help="cpu: this process's CPU time (default; robust to other load), wall: elapsed time",
    )
    parser.add_argument("--obs-dim", type=int_arg, default=30, help="observation size (default 30, lego-2x2)")
    parser.add_argument("--act-dim", type=int_arg, default=6, help="action size (default 6, lego-2x2 torque mode)")


def _data(n: int, obs_dim: int, act_dim: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {
        "obs": rng.standard_normal((n, obs_dim)).astype(np.float32),
        "next_obs": rng.standard_normal((n, obs_dim)).astype(np.float32),
        "act": rng.uniform(-1, 1, (n, act_dim)).astype(np.float32),
        "rew": -rng.uniform(0.01, 0.05, n).astype(np.float32),
        "done": np.zeros(n, np.float32),
    }


def _gddpg(args, hidden, data):
    from gddpg.rl import DDPG, DDPGConfig, ReplayBuffer

    cfg = DDPGConfig(
        hidden_sizes=hidden, batch_size=args.batch_size, buffer_size=args.buffer, actor_lr=1e-3, critic_lr=1e-3
    )
    agent = DDPG(args.obs_dim, args.act_dim, cfg)
    buf = ReplayBuffer(args.obs_dim, args.act_dim, args.buffer)
    n = len(data["rew"])
    buf.obs[:n], buf.next_obs[:n], buf.act[:n] = (torch.from_numpy(data[k]) for k in ("obs", "next_obs", "act"))
    buf.rew[:n], buf.done[:n] = torch.from_numpy(data["rew"]), torch.from_numpy(data["done"])
    buf.size = buf.pos = n

    def step(k: int) -> None:
        for _ in range(k):
            agent.update(buf.sample(args.batch_size))

    return step


def _sb3(args, hidden, data):
    import gymnasium as gym
    from stable_baselines3 import DDPG as SB3DDPG
    from stable_baselines3.common.logger import configure

    class _Dummy(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (args.obs_dim,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (args.act_dim,), np.float32)

        def reset(self, *, seed=None, options=None):
            return np.zeros(args.obs_dim, np.float32), {}

        def step(self, action):
            return np.zeros(args.obs_dim, np.float32), 0.0, False, False, {}

    model = SB3DDPG(
        "MlpPolicy",
        _Dummy(),
        learning_rate=1e-3,
        buffer_size=args.buffer,
        batch_size=args.batch_size,
        tau=0.001,
        gamma=0.99,
        policy_kwargs={"net_arch": list(hidden)},
        device="cpu",
        seed=0,
    )
    model.set_logger(configure(None, [""]))
    rb, n = model.replay_buffer, len(data["rew"])
    rb.observations[:n, 0], rb.next_observations[:n, 0], rb.actions[:n, 0] = data["obs"], data["next_obs"], data["act"]
    rb.rewards[:n, 0], rb.dones[:n, 0] = data["rew"], data["done"]
    rb.pos, rb.full = n % rb.buffer_size, n >= rb.buffer_size
    if not rb.full:
        rb.pos = n

    def step(k: int) -> None:
        model.train(gradient_steps=k, batch_size=args.batch_size)

    return step


def run(args: argparse.Namespace) -> int:
    try:
        import stable_baselines3
    except ImportError:
        print("stable-baselines3 is not installed: `pip install stable-baselines3` (benchmark only)")
        return 1
    hidden = tuple(int(h) for h in args.hidden_sizes.split(","))
    for name, v, lo in (
        ("batch-size", args.batch_size, 1),
        ("updates", args.updates, 1),
        ("repeats", args.repeats, 1),
        ("threads", args.threads, 1),
        ("buffer", args.buffer, args.batch_size),
    ):
        if v < lo:
            raise ValueError(f"--{name} must be >= {lo}; got {v}")
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    data = _data(args.buffer, args.obs_dim, args.act_dim)
    learners = {"gddpg": _gddpg(args, hidden, data), "sb3": _sb3(args, hidden, data)}
    print(
        f"DDPG gradient updates/s, CPU, {torch.get_num_threads()} thread(s), torch {torch.__version__}, "
        f"stable-baselines3 {stable_baselines3.__version__}"
    )
    print(
        f"obs {args.obs_dim}, act {args.act_dim}, hidden {hidden}, batch {args.batch_size}, buffer "
        f"{args.buffer}, {args.repeats} x {args.updates} updates each, {args.clock} time"
    )
    for step in learners.values():  # warm-up (allocator, first-call overheads)
        step(max(20, args.updates // 10))
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    rates: dict[str, list[float]] = {k: [] for k in learners}
    for _ in range(args.repeats):
        for name, step in learners.items():
            t0 = clock()
            step(args.updates)
            rates[name].append(args.updates / (clock() - t0))
    med = {k: statistics.median(v) for k, v in rates.items()}
    for k, v in rates.items():
        print(f"{k:6s} median {med[k]:8.1f} updates/s  (repeats: {', '.join(f'{r:.0f}' for r in v)})")
    print(f"ratio {med['gddpg'] / med['sb3']:.3f}")
    return 0
