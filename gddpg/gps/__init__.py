"""Guided Policy Search trajectory optimization: the semi-supervisor of guided-DDPG.

Paper (Fan, Luo, Tomizuka, ICRA 2019) Sec. II-B and III, eqs. (13)-(15),
Alg. 1 lines 5-10. The algorithms are NumPy (no torch); the only MuJoCo call is
:func:`~gddpg.gps.trajopt.state_with_point_velocities`, which reads the cost
points' Jacobians from the env's model (and imports ``mujoco`` when it runs).
One concept per module:

* :mod:`~gddpg.gps.dynamics`: :class:`LinearGaussianDynamics`, :func:`fit_dynamics`, :class:`DynamicsPrior` (GMM prior).
* :mod:`~gddpg.gps.policy`: :class:`LinearGaussianPolicy`, :func:`linearize_policy`, :class:`ActorController`, :class:`ResidualActorController`.
* :mod:`~gddpg.gps.cost`: :class:`QuadraticCost`, :class:`AssemblyCost` (second-order expansion of the env cost).
* :mod:`~gddpg.gps.lqr`: :func:`lqr` (backward pass), :func:`forward`, :func:`kl_divergence`,
  :func:`constrained_update` (dual on eta), :func:`expected_cost`, :class:`TrustRegion`, :func:`improvement`.
* :mod:`~gddpg.gps.trajopt`: :func:`sample_data`, :class:`Samples`, :class:`TrajectoryOptimizer` (the iLQG loop).
* :mod:`~gddpg.gps.supervision`: Q-values for the critic (eq. (15)).
* :mod:`~gddpg.gps.gmm`, :mod:`~gddpg.gps.gaussian`: the Gaussian-mixture prior and the NIW fit.
"""

from gddpg.gps.cost import AssemblyCost, QuadraticCost
from gddpg.gps.dynamics import DynamicsPrior, LinearGaussianDynamics, fit_dynamics
from gddpg.gps.gaussian import NIWPrior
from gddpg.gps.gmm import GaussianMixture
from gddpg.gps.lqr import ConstrainedUpdate, LQRInfo, Marginals, QuuNotPositiveDefinite, TrustRegion, constrained_update, expected_cost, forward, improvement, kl_divergence, lqr
from gddpg.gps.policy import ActorController, LinearGaussianPolicy, ResidualActorController, linearize_policy
from gddpg.gps.supervision import monte_carlo_q_values, quadratic_q_values, reward_q_function, supervision_q_values
from gddpg.gps.trajopt import IterationLog, Samples, TrajectoryOptimizer, sample_data, state_without_wrench

__all__ = [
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
    "state_without_wrench",
    "supervision_q_values",
]
