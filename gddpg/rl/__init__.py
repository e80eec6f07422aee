"""Model-free RL core: DDPG (paper eqs. 2-5), TD3 and SAC, one training loop, checkpoints.

>>> from gddpg.rl import Trainer, TrainConfig, DDPGConfig
>>> Trainer("ddpg", "Pendulum-v1", DDPGConfig(), TrainConfig(rollouts=50), out_dir="runs/ddpg").train()  # doctest: +SKIP
"""

from gddpg.rl.base import ALGORITHMS, Agent, get_algorithm, register
from gddpg.rl.buffer import Batch, ReplayBuffer
from gddpg.rl.config import AgentConfig, TrainConfig
from gddpg.rl.ddpg import DDPG, DDPGConfig, actor_ascent_loss, critic_regression_loss, critic_target
from gddpg.rl.noise import GaussianNoise, OrnsteinUhlenbeckNoise
from gddpg.rl.sac import SAC, SACConfig
from gddpg.rl.scaling import Scaling
from gddpg.rl.td3 import TD3, TD3Config
from gddpg.rl.trainer import NonFiniteError, Trainer, evaluate_policy, load_agent, load_checkpoint, make_trainer

__all__ = [
    "ALGORITHMS",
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
    "get_algorithm",
    "load_agent",
    "load_checkpoint",
    "make_trainer",
    "register",
]
