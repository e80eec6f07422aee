"""Low-level control of the UR5: from an end-effector twist to joint torques.

The arm's joints are strongly damped (see ``assets/ur5.xml``) and gravity is
compensated inside MuJoCo, so a joint torque ``D qd`` holds a joint velocity
``qd`` at steady state. :func:`twist_to_ctrl` uses that as a feed-forward,
adds a velocity-error feedback, and maps a desired part twist to normalized
motor commands through the part-site Jacobian. :class:`CartesianController`
tracks translational velocity commands (the paper's real-robot action space)
while holding the part's orientation; the scripted insertion uses the same
law in torque mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

# The fixture frame and a seated part share this orientation: part z up.
IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site_id: int) -> np.ndarray:
    """The (6, nv) Jacobian [linear; angular] of a site, world frame."""
    jac = np.zeros((6, model.nv))
    mujoco.mj_jacSite(model, data, jac[:3], jac[3:], site_id)
    return jac


def orientation_error(data: mujoco.MjData, site_id: int, target_quat: np.ndarray = IDENTITY_QUAT) -> np.ndarray:
    """Rotation vector (world frame, rad) that takes the target orientation to the site's."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[site_id])
    inv = np.empty(4)
    mujoco.mju_negQuat(inv, target_quat)
    err = np.empty(4)
    mujoco.mju_mulQuat(err, quat, inv)
    vel = np.empty(3)
    mujoco.mju_quat2Vel(vel, err, 1.0)
    return vel


def twist_to_ctrl(
    model: mujoco.MjModel, data: mujoco.MjData, site_id: int, twist: np.ndarray, kv: float = 0.5
) -> np.ndarray:
    """Normalized motor commands that move ``site_id`` with ``twist`` = [v; w] (world frame).

    Joint velocities come from the Jacobian (damped least squares, so a near
    singular pose gives a bounded answer); torque = damping * qd_des +
    kv * damping * (qd_des - qd), divided by the motor gear and clipped to
    [-1, 1].
    """
    jac = site_jacobian(model, data, site_id)
    qd_des = jac.T @ np.linalg.solve(jac @ jac.T + 1e-8 * np.eye(6), twist)
    damping = model.dof_damping
    tau = damping * (qd_des + kv * (qd_des - data.qvel))
    return np.clip(tau / model.actuator_gear[:, 0], -1.0, 1.0)


@dataclass
class CartesianGains:
    """Gains of :class:`CartesianController`.

    ``kp`` (1/s) pulls the part toward its integrated reference position,
    ``ko`` (1/s) holds the orientation, ``max_lag`` (m) bounds how far the
    reference may run ahead of a blocked part (so contact force stays
    bounded), ``kv`` is the velocity feedback of :func:`twist_to_ctrl`.
    """

    kp: float = 20.0
    ko: float = 60.0
    max_lag: float = 0.002
    kv: float = 0.5


class CartesianController:
    """Tracks a translational velocity command of the part, holding its orientation."""

    def __init__(self, model: mujoco.MjModel, site_id: int, gains: CartesianGains | None = None):
        self.model, self.site_id = model, site_id
        self.gains = gains or CartesianGains()
        self.reference = np.zeros(3)
        self.target_quat = IDENTITY_QUAT.copy()

    def reset(self, data: mujoco.MjData) -> None:
        self.reference = data.site_xpos[self.site_id].copy()

    def twist(
        self,
        data: mujoco.MjData,
        velocity: np.ndarray,
        dt: float,
        max_speed: float | None = None,
        free: bool = False,
    ) -> np.ndarray:
        """Advance the reference by ``velocity * dt``; the part twist [v; w] that tracks it.

        ``max_speed`` (m/s; None: none) caps the commanded velocity, so the reference moves no faster (a reduced-speed
        zone), and with ``free`` (the part touches nothing) the whole linear twist, so it arrives no faster; in
        contact the pull toward a reference the part lags behind is not capped, so a blocked part still presses.
        """
        g = self.gains
        pos = data.site_xpos[self.site_id]
        velocity = _capped(velocity, max_speed)
        self.reference = self.reference + velocity * dt
        lag = self.reference - pos
        norm = np.linalg.norm(lag)
        if norm > g.max_lag:
            self.reference = pos + lag * (g.max_lag / norm)
            lag = self.reference - pos
        linear = velocity + g.kp * lag
        if free:
            linear = _capped(linear, max_speed)
        return np.concatenate([linear, -g.ko * orientation_error(data, self.site_id, self.target_quat)])

    def ctrl(
        self,
        data: mujoco.MjData,
        velocity: np.ndarray,
        dt: float,
        max_speed: float | None = None,
        free: bool = False,
    ) -> np.ndarray:
        """Normalized motor commands that track ``velocity`` over the next ``dt`` seconds (``max_speed``, ``free``: as
        :meth:`twist`)."""
        twist = self.twist(data, velocity, dt, max_speed, free)
        return twist_to_ctrl(self.model, data, self.site_id, twist, self.gains.kv)


def _capped(v: np.ndarray, max_speed: float | None) -> np.ndarray:
    """``v`` scaled down to length ``max_speed`` where it is longer (None: unchanged)."""
    if max_speed is None:
        return v
    n = float(np.linalg.norm(v))
    return v * (max_speed / n) if n > max_speed else v
