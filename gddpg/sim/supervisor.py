"""What the trajectory optimizer (:mod:`gddpg.gps`) reads from the assembly env: its Markov states and its action
noise in physical units.

:mod:`gddpg.gps` knows no env: its callers pass it a state function
(:data:`STATE_FUNCTIONS`, its ``state_fn``) and a noise std in action units
(:func:`action_std`, its ``init_std``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from gddpg.sim.layout import STATE_WRENCH
from gddpg.validation import check_positive


def full_state(env: Any) -> np.ndarray:
    """The assembly env's full 27-dim state (``env.unwrapped.get_state()``; the paper keeps the wrench in it).

    Args:
        env: the assembly env (or a wrapper of it).
    """
    return env.unwrapped.get_state()


def state_without_wrench(env: Any) -> np.ndarray:
    """The assembly env's state without the wrist force/torque (:data:`~gddpg.sim.layout.STATE_WRENCH`): 21 dims, the
    point errors where they were.

    The wrench changes by newtons over a fraction of a millimetre of contact,
    and a linear model of it, propagated over the horizon, predicts a wildly
    spread state: Laplace estimates of the cost far above the rollouts' own
    costs, then a collapsed trust region. The paper keeps the wrench in the
    state; the documentation's supervisor page compares the two states.

    Args:
        env: the assembly env (or a wrapper of it).
    """
    return env.unwrapped.get_state()[: STATE_WRENCH.start]


def state_with_point_velocities(env: Any) -> np.ndarray:
    """:func:`state_without_wrench` plus the world-frame velocities of the cost points (30 dims; the point errors
    where they were, their velocities at [21:30]).

    GPS puts end-effector points *and their velocities* in the state
    (cbfinn/gps ``END_EFFECTOR_POINT_VELOCITIES`` in ``experiments/mjc_example/hyperparams.py``).
    Here the point velocities are J_p(q) qdot, which the joint velocities
    already determine up to the (slowly varying) Jacobian, so they add no
    information to a Markov state, only a linear coordinate in which the
    fitted model can write x_{t+1} of the points directly.

    Args:
        env: the assembly env (or a wrapper of it).
    """
    u = env.unwrapped
    vel = np.empty(6)
    pv = []
    for site in u.point_sites:
        mujoco.mj_objectVelocity(u.model, u.data, mujoco.mjtObj.mjOBJ_SITE, int(site), vel, 0)
        pv.append(vel[3:].copy())
    return np.concatenate([u.get_state()[: STATE_WRENCH.start], *pv])


# the states a supervisor can read the env in, by name (guided-DDPG's supervisor_state, bench supervisor's --state)
STATE_FUNCTIONS: dict[str, Callable[[Any], np.ndarray]] = {
    "no-wrench": state_without_wrench,
    "point-velocities": state_with_point_velocities,
    "full": full_state,
}


def action_std(env: Any, fraction: float) -> np.ndarray:
    """Normalized action std that is ``fraction`` of the actuator limits, per action dimension, (dU,).

    In torque mode an action of 1 is ``torque_scale`` of each joint's torque
    limit (UR5 model: 150 N m on the first three joints, 28 N m on the
    wrist), so a std of ``fraction`` of the limits is ``fraction / torque_scale``
    in action units: fraction 0.01 is 1.5 N m / 0.28 N m at any torque
    scale. In cartesian mode an action of 1 is ``max_velocity`` (the limit),
    so it is ``fraction`` itself. Used to state the supervisor's noise in
    physical units (:class:`~gddpg.gps.trajopt.TrajectoryOptimizer` ``init_std``, guided-DDPG's ``trajopt_noise``).

    Args:
        env: the assembly env (or a wrapper of it); its options are :attr:`~gddpg.sim.env.AssemblyEnv.options`.
        fraction: std as a fraction of the limits, > 0.
    """
    fraction = check_positive("fraction", fraction, 0.0)
    options = env.unwrapped.options
    scale = options.torque_scale if options.action_mode == "torque" else 1.0
    return np.full(int(np.prod(env.action_space.shape)), fraction / scale)


__all__ = ["STATE_FUNCTIONS", "action_std", "full_state", "state_with_point_velocities", "state_without_wrench"]
