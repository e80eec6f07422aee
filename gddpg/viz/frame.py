"""One instant of the scene to draw: body poses plus what the overlays show.

A :class:`Frame` is captured from MuJoCo's data (and, when given, an
:class:`gddpg.sim.env.AssemblyEnv` and its step info); the live viewer draws it
and a :class:`gddpg.viz.replay.Recording` stores it. Capturing copies a few
small arrays and does no drawing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from gddpg.viz.scene import SceneModel


@dataclass
class Frame:
    """What to draw at one instant (world frame, SI units)."""

    time: float  # simulation time, s
    body_pos: np.ndarray  # (n, 3) moving bodies (SceneModel.moving_ids order)
    body_quat: np.ndarray  # (n, 4) w x y z
    body_mat: np.ndarray  # (n, 3, 3) rotation matrices (exact poses for the live view)
    force_origin: np.ndarray | None = None  # (3,) F/T site position
    part_origin: np.ndarray | None = None  # (3,) the held part's site (where the arrow is drawn by default)
    force: np.ndarray | None = None  # (3,) wrist force in the world frame, N
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (k, 3) contact points
    true_hole: np.ndarray | None = None  # (3,)
    nominal_hole: np.ndarray | None = None  # (3,)
    readouts: dict[str, float] = field(default_factory=dict)  # depth_mm, force_n (contact), peak_force_n, wrist_force_n


def capture(
    scene: SceneModel, data: mujoco.MjData, env: Any = None, info: dict | None = None, peak_force: float | None = None
) -> Frame:
    """Snapshot ``data`` (and the env's F/T, holes and step info when given).

    Args:
        scene: the mirrored model (which bodies move).
        data: MjData with current kinematics.
        env: an AssemblyEnv-like object with ``wrist_wrench()``, ``ft_site``,
            ``part_site``, ``true_hole``, ``nominal_hole`` (any subset); None
            for a bare model.
        info: the last step's info dict (``insertion_depth``, ``contact_force``).
        peak_force: the largest contact force so far this episode, N.
    """
    ids = scene.moving_ids
    frame = Frame(
        float(data.time), data.xpos[ids].copy(), data.xquat[ids].copy(), data.xmat[ids].reshape(-1, 3, 3).copy()
    )
    frame.contacts = data.contact.pos[: data.ncon].copy()
    if env is not None:
        site = getattr(env, "ft_site", None)
        if site is not None and hasattr(env, "wrist_wrench"):
            frame.force_origin = data.site_xpos[site].copy()
            frame.force = data.site_xmat[site].reshape(3, 3) @ np.asarray(env.wrist_wrench())[:3]
        part = getattr(env, "part_site", None)
        if part is not None:
            frame.part_origin = data.site_xpos[part].copy()
        for name in ("true_hole", "nominal_hole"):
            value = getattr(env, name, None)
            if value is not None:
                setattr(frame, name, np.array(value, dtype=float))
    if info:
        if "insertion_depth" in info:
            frame.readouts["depth_mm"] = 1e3 * float(info["insertion_depth"])
        if "contact_force" in info:
            frame.readouts["force_n"] = float(info["contact_force"])
    if peak_force is not None:
        frame.readouts["peak_force_n"] = float(peak_force)
    if frame.force is not None:
        frame.readouts["wrist_force_n"] = float(np.linalg.norm(frame.force))
    return frame


def readout_text(readouts: dict[str, float]) -> str:
    """One line for a frame's readouts, e.g. ``depth 3.20 mm  contact 4.1 N  peak 12.0 N  F/T 1.2 N``."""
    labels = (
        ("depth_mm", "depth {:.2f} mm"),
        ("force_n", "contact {:.1f} N"),
        ("peak_force_n", "peak {:.1f} N"),
        ("wrist_force_n", "F/T {:.1f} N"),
    )
    return "  ".join(fmt.format(readouts[key]) for key, fmt in labels if key in readouts)
