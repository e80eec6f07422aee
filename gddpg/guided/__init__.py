"""Guided-DDPG: the paper's Algorithm 1 with eqs. (15)-(16), and the supervision variants of Fig. 5.

The trajectory optimizer of :mod:`gddpg.gps` is a *semi-supervisor*: each
epoch it starts from the actor's behaviour (Alg. 1 line 4), improves it for
N_trajopt KL-constrained sub-iterations (lines 5-10, every sample into R_2),
then samples the final trajectory distribution into R_1 with Q-value targets
(line 11). The actor then explores for N_ddpg rollouts (lines 12-22); at
every step the critic follows eq. (15) and the actor eq. (16), both pulled
toward the supervisor with the weight w_to = c / (c + N_roll) that decays as
the actor's rollouts N_roll accumulate. N_ddpg grows by N_inc per epoch.

One concept per module:

* :mod:`~gddpg.guided.losses`: eqs. (15)-(16)'s supervision terms and w_to, pure functions of tensors.
* :mod:`~gddpg.guided.agent`: :class:`GuidedDDPG`, whose :meth:`~GuidedDDPG.update` is DDPG's plus those two terms.
* :mod:`~gddpg.guided.buffer`: :class:`SupervisionBuffer`, R_1.
* :mod:`~gddpg.guided.config`: :class:`GuidedDDPGConfig` (the paper's Sec. IV-A values) and :data:`VARIANTS` (Fig. 5).
* :mod:`~gddpg.guided.algorithm`: :class:`GuidedTrainer`, whose :meth:`~GuidedTrainer.epoch` is Alg. 1's outline.

Variants (Fig. 5), as flags of the same code (:data:`VARIANTS`):
``critic_guidance=False`` (no critic guidance), ``actor_guidance=False`` (no
policy guidance), both False (DDPG with the supervision data only put in the
replay buffer), and ``trajopt=False`` (pure DDPG on the same schedule).

Every rollout, the supervisor's included, is one row of ``progress.csv`` (the
paper's comparisons count both), with the phase, w_to, eta, KL and trust
region logged; checkpoints hold the supervisor's state as well, so a resumed
run continues exactly.

Imports of gddpg: gps, rl, sim, validation.
"""

from gddpg.gps.supervision import ABSURD_Q_FACTOR, closed_loop_growth, implausible_supervision
from gddpg.guided.agent import GuidedDDPG
from gddpg.guided.algorithm import GuidedTrainer, Schedule
from gddpg.guided.buffer import SupervisionBuffer
from gddpg.guided.config import VARIANTS, GuidedDDPGConfig
from gddpg.guided.losses import CRITIC_TARGETS, actor_supervision_loss, critic_supervision_loss, supervision_weight

__all__ = [
    "ABSURD_Q_FACTOR",
    "CRITIC_TARGETS",
    "VARIANTS",
    "GuidedDDPG",
    "GuidedDDPGConfig",
    "GuidedTrainer",
    "Schedule",
    "SupervisionBuffer",
    "actor_supervision_loss",
    "closed_loop_growth",
    "critic_supervision_loss",
    "implausible_supervision",
    "supervision_weight",
]
