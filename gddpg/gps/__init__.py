"""Guided Policy Search trajectory optimization: the semi-supervisor of guided-DDPG.

Paper (Fan, Luo, Tomizuka, ICRA 2019) Sec. II-B and III, eqs. (13)-(15),
Alg. 1 lines 5-10. Pure NumPy: its modules import no torch, no simulator and nothing of
:mod:`gddpg.sim`, only :mod:`gddpg.validation`. It runs on any Gymnasium env
with fixed-length episodes; what is specific to the assembly env comes from the
caller: the state (``state_fn``, :data:`gddpg.sim.supervisor.STATE_FUNCTIONS`),
where the cost points sit in it and the action weight (:class:`AssemblyCost`'
``point_slice`` and ``action_weight``), the noise in physical units
(``init_std``, :func:`gddpg.sim.supervisor.action_std`). One concept per module:

* :mod:`~gddpg.gps.dynamics`: :class:`LinearGaussianDynamics`, :func:`fit_dynamics`, :class:`DynamicsPrior` (GMM prior).
* :mod:`~gddpg.gps.policy`: :class:`LinearGaussianPolicy`, :func:`linearize_policy`, :class:`ActorController`,
  :class:`ResidualActorController`.
* :mod:`~gddpg.gps.cost`: :class:`QuadraticCost`, :class:`AssemblyCost` (second-order expansion of the env cost),
  :func:`smooth_cost`.
* :mod:`~gddpg.gps.lqr`: :func:`lqr` (backward pass), :func:`forward`, :func:`kl_divergence`,
  :func:`constrained_update` (dual on eta; control-limited with :class:`ActionLimits`, :func:`box_qp`),
  :func:`expected_cost`, :class:`TrustRegion`, :func:`improvement`.
* :mod:`~gddpg.gps.trajopt`: :func:`sample_data`, :class:`Samples`, :class:`TrajectoryOptimizer` (the iLQG loop).
* :mod:`~gddpg.gps.supervision`: Q-values for the critic (eq. (15)).
* :mod:`~gddpg.gps.gmm`, :mod:`~gddpg.gps.gaussian`: the Gaussian-mixture prior and the NIW fit.

Imports of gddpg: validation.
Never imports: torch, mujoco.
"""

from gddpg.gps.cost import AssemblyCost, QuadraticCost, smooth_cost
from gddpg.gps.dynamics import DynamicsPrior, LinearGaussianDynamics, fit_dynamics
from gddpg.gps.gaussian import NIWPrior
from gddpg.gps.gmm import GaussianMixture
from gddpg.gps.lqr import (
    ActionLimits,
    ConstrainedUpdate,
    LQRInfo,
    Marginals,
    QuuNotPositiveDefinite,
    TrustRegion,
    box_qp,
    clip_policy,
    constrained_update,
    expected_cost,
    forward,
    improvement,
    kl_divergence,
    lqr,
)
from gddpg.gps.policy import ActorController, LinearGaussianPolicy, ResidualActorController, linearize_policy
from gddpg.gps.supervision import monte_carlo_q_values, quadratic_q_values, reward_q_function, supervision_q_values
from gddpg.gps.trajopt import IterationLog, Samples, TrajectoryOptimizer, sample_data

__all__ = [
    "ActionLimits",
    "ActorController",
    "AssemblyCost",
    "ConstrainedUpdate",
    "DynamicsPrior",
    "GaussianMixture",
    "IterationLog",
    "LQRInfo",
    "LinearGaussianDynamics",
    "LinearGaussianPolicy",
    "Marginals",
    "NIWPrior",
    "QuadraticCost",
    "QuuNotPositiveDefinite",
    "ResidualActorController",
    "Samples",
    "TrajectoryOptimizer",
    "TrustRegion",
    "box_qp",
    "clip_policy",
    "constrained_update",
    "expected_cost",
    "fit_dynamics",
    "forward",
    "improvement",
    "kl_divergence",
    "linearize_policy",
    "lqr",
    "monte_carlo_q_values",
    "quadratic_q_values",
    "reward_q_function",
    "sample_data",
    "smooth_cost",
    "supervision_q_values",
]
