"""Model-free RL core: DDPG (paper eqs. 2-5), TD3 and SAC, one training loop, checkpoints.

The loop (:mod:`~gddpg.rl.trainer`) takes an agent class; this package looks
no algorithm up by name (that table is :mod:`gddpg.algorithms`). Beside the
loop: checkpoint files (:mod:`~gddpg.rl.checkpoint`), stopping on a signal
(:mod:`~gddpg.rl.interrupts`), and episode seeds and evaluation
(:mod:`~gddpg.rl.episodes`).

>>> from gddpg.rl import DDPG, Trainer, TrainConfig, DDPGConfig
>>> Trainer(DDPG, "Pendulum-v1", DDPGConfig(), TrainConfig(rollouts=50), out_dir="runs/ddpg").train()  # doctest: +SKIP

Imports of gddpg: rundir, runlog, sim, validation.
"""

from gddpg.rl.base import Agent
from gddpg.rl.buffer import Batch, ReplayBuffer
from gddpg.rl.checkpoint import export_policy, load_checkpoint
from gddpg.rl.config import AgentConfig, TrainConfig
from gddpg.rl.ddpg import DDPG, DDPGConfig, actor_ascent_loss, critic_regression_loss, critic_target
from gddpg.rl.episodes import evaluate_policy
from gddpg.rl.noise import GaussianNoise, OrnsteinUhlenbeckNoise
from gddpg.rl.sac import SAC, SACConfig
from gddpg.rl.scaling import Scaling
from gddpg.rl.td3 import TD3, TD3Config
from gddpg.rl.trainer import NonFiniteError, Trainer

__all__ = [
    "DDPG",
    "SAC",
    "TD3",
    "Agent",
    "AgentConfig",
    "Batch",
    "DDPGConfig",
    "GaussianNoise",
    "NonFiniteError",
    "OrnsteinUhlenbeckNoise",
    "ReplayBuffer",
    "SACConfig",
    "Scaling",
    "TD3Config",
    "TrainConfig",
    "Trainer",
    "actor_ascent_loss",
    "critic_regression_loss",
    "critic_target",
    "evaluate_policy",
    "export_policy",
    "load_checkpoint",
]
