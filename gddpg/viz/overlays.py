"""Overlays that explain contact-rich insertion: F/T arrow, contact points, hole frames.

:func:`overlay_states` turns a :class:`~gddpg.viz.frame.Frame` into the pose,
scale and visibility of each overlay node; the live viewer sends those as
transforms and the replay turns them into animation tracks. The nodes'
geometry is made once by :func:`gddpg.viz.objects.overlay_objects`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gddpg.viz.frame import Frame
from gddpg.viz.scene import ROOT

FORCE_PATH = f"{ROOT}/overlays/force"
FORCE_SHAFT = f"{FORCE_PATH}/shaft"
FORCE_HEAD = f"{FORCE_PATH}/head"
CONTACT_PATH = f"{ROOT}/overlays/contacts"
HOLE_TRUE = f"{ROOT}/overlays/hole_true"
HOLE_NOMINAL = f"{ROOT}/overlays/hole_nominal"
READOUT_PATH = f"{ROOT}/overlays/readout"
FORCE_ANCHORS = ("part", "sensor")
_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])
_ONES = np.ones(3)


def _positive(name: str, value: float, hi: float, unit: str) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not 0 < value <= hi:
        raise ValueError(f"{name} must be a number in (0, {hi:g}]{unit}; got {value!r}")
    return float(value)


@dataclass(frozen=True)
class OverlayOptions:
    """Which overlays to draw, and how big.

    Args:
        force_arrow: draw the wrist F/T force (the sensor's reading, in the
            world frame) as an arrow.
        force_anchor: where the arrow starts: "part" (the held part's site,
            in view of the hole close-up; falls back to the sensor) or "sensor".
        force_scale: arrow length per newton, m/N, in (0, 1].
        max_arrow: longest arrow drawn, m, in (0, 2].
        contacts: draw MuJoCo's contact points as small spheres.
        max_contacts: spheres available for contacts, in [1, 256].
        hole_frames: draw the true hole frame, and the nominal (estimated) one
            when it differs by more than ``offset_tolerance``.
        readouts: show depth and forces (live: a text panel; replay: an HTML line).
        frame_size, arrow_radius, arrow_head, contact_radius: sizes in m.
        offset_tolerance: smallest hole offset (m) that shows the nominal frame.
    """

    force_arrow: bool = True
    force_anchor: str = "part"
    force_scale: float = 0.01
    max_arrow: float = 0.05
    contacts: bool = True
    max_contacts: int = 16
    hole_frames: bool = True
    readouts: bool = True
    frame_size: float = 0.02
    arrow_radius: float = 0.0008
    arrow_head: float = 0.004
    contact_radius: float = 0.0006
    offset_tolerance: float = 1e-6
    force_rgb: tuple[float, float, float] = (1.0, 0.65, 0.0)
    contact_rgb: tuple[float, float, float] = (1.0, 1.0, 0.2)

    def __post_init__(self):
        if self.force_anchor not in FORCE_ANCHORS:
            raise ValueError(f"force_anchor must be one of {', '.join(FORCE_ANCHORS)}; got {self.force_anchor!r}")
        _positive("force_scale", self.force_scale, 1.0, " m/N")
        _positive("max_arrow", self.max_arrow, 2.0, " m")
        for name in ("frame_size", "arrow_radius", "arrow_head", "contact_radius"):
            _positive(name, getattr(self, name), 1.0, " m")
        if (
            not isinstance(self.max_contacts, int)
            or isinstance(self.max_contacts, bool)
            or not 1 <= self.max_contacts <= 256
        ):
            raise ValueError(f"max_contacts must be an integer in [1, 256]; got {self.max_contacts!r}")


@dataclass
class NodeState:
    """Pose (position, quaternion w x y z), scale and visibility of one overlay node."""

    position: np.ndarray
    quaternion: np.ndarray
    scale: np.ndarray
    visible: bool

    def matrix(self) -> np.ndarray:
        """The node's 4x4 transform (rotation times scale, then translation)."""
        if self.quaternion is _IDENTITY_QUAT and self.scale is _ONES:  # most nodes: a translation
            out = np.eye(4)
            out[:3, 3] = self.position
            return out
        w, x, y, z = self.quaternion
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        out = np.eye(4)
        out[:3, :3] = rot * self.scale[None, :]
        out[:3, 3] = self.position
        return out


def quat_y_to(direction: np.ndarray) -> np.ndarray:
    """Quaternion (w x y z) of the shortest rotation taking +y onto ``direction`` (non-zero)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    c = d[1]  # cos of the angle between +y and d
    if c < -1.0 + 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])  # 180 deg about z
    axis = np.array([d[2], 0.0, -d[0]])  # y x d
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def _still(position: np.ndarray, visible: bool) -> NodeState:
    return NodeState(np.asarray(position, dtype=float), _IDENTITY_QUAT, _ONES, visible)


def overlay_states(frame: Frame, opts: OverlayOptions) -> dict[str, NodeState]:
    """Each overlay node's state for ``frame`` (only the enabled overlays).

    Args:
        frame: the captured instant.
        opts: overlay options (sizes and which overlays).
    """
    out: dict[str, NodeState] = {}
    zero = np.zeros(3)
    if opts.force_arrow:
        f = frame.force
        magnitude = 0.0 if f is None else float(np.linalg.norm(f))
        length = min(magnitude * opts.force_scale, opts.max_arrow)
        shown = length > 1e-4  # below 0.1 mm the arrow is just noise
        origin = (
            frame.part_origin if opts.force_anchor == "part" and frame.part_origin is not None else frame.force_origin
        )
        origin = origin if origin is not None else zero
        quat = quat_y_to(f) if shown else _IDENTITY_QUAT
        out[FORCE_PATH] = NodeState(np.asarray(origin, dtype=float), quat, _ONES, shown)
        # Short arrows shrink their head too, so the tip is always at the scaled length.
        head = min(opts.arrow_head, length / 2)
        shaft = max(length - head, 1e-6)
        out[FORCE_SHAFT] = NodeState(zero, _IDENTITY_QUAT, np.array([1.0, shaft, 1.0]), True)
        out[FORCE_HEAD] = NodeState(
            np.array([0.0, shaft, 0.0]), _IDENTITY_QUAT, np.full(3, max(head / opts.arrow_head, 1e-6)), True
        )
    if opts.contacts:
        pts = frame.contacts[: opts.max_contacts]
        for i in range(opts.max_contacts):
            out[f"{CONTACT_PATH}/c{i}"] = _still(pts[i] if i < len(pts) else zero, i < len(pts))
    if opts.hole_frames:
        true_hole, nominal = frame.true_hole, frame.nominal_hole
        out[HOLE_TRUE] = _still(true_hole if true_hole is not None else zero, true_hole is not None)
        offset = (
            nominal is not None
            and true_hole is not None
            and float(np.linalg.norm(nominal - true_hole)) > opts.offset_tolerance
        )
        out[HOLE_NOMINAL] = _still(nominal if nominal is not None else zero, bool(offset))
    return out
