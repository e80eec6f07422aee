"""Camera presets for meshcat: where the orbit camera looks from and at.

meshcat's camera sits at ``/Cameras/default/rotated/<object>``, under a node
rotated +90 deg about x (three.js is y-up, the scene z-up), so an eye offset
(dx, dy, dz) is the camera position (dx, dz, -dy). The orbit controls always
look at the browser's world origin, and meshcat 0.3's protocol cannot move
their target; so a preset moves the *scene* instead: the mirrored tree
(``ROOT``) is shifted by -target, which puts the target at the origin. The
grid and axes helpers, drawn at that origin, are hidden then.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gddpg.viz import wire
from gddpg.viz.scene import ROOT

# Looking at the hole from the front-right, slightly above: the brick and the opening both in view.
HOLE_VIEW_DIRECTION = np.array([0.45, -0.75, 0.50])


@dataclass(frozen=True)
class CameraPreset:
    """An orbit camera: looks at ``target`` from ``target + offset`` (world, m).

    Args:
        target: the point the camera orbits, (3,).
        offset: eye position relative to the target, (3,), non-zero.
        near: near clipping distance (m), > 0 (meshcat's 0.01 clips close-ups).
        fov: vertical field of view, degrees in (1, 170).
    """

    target: tuple[float, float, float]
    offset: tuple[float, float, float]
    near: float = 0.001
    fov: float = 50.0

    def __post_init__(self):
        if len(self.target) != 3 or len(self.offset) != 3 or not np.all(np.isfinite(np.r_[self.target, self.offset])):
            raise ValueError(f"target and offset must be finite 3-vectors; got {self.target!r}, {self.offset!r}")
        if np.linalg.norm(self.offset) <= 0:
            raise ValueError("offset must be non-zero (the eye cannot sit on the target)")
        if not 0 < self.near < np.linalg.norm(self.offset):
            raise ValueError(f"near must be in (0, |offset|) m; got {self.near!r}")
        if not 1 < self.fov < 170:
            raise ValueError(f"fov must be in (1, 170) degrees; got {self.fov!r}")

    def commands(self) -> list[dict[str, Any]]:
        """The meshcat commands that place the camera."""
        dx, dy, dz = (float(v) for v in self.offset)
        shift = np.eye(4)
        shift[:3, 3] = -np.asarray(self.target, dtype=float)
        cam = "/Cameras/default/rotated/<object>"
        helpers_shown = bool(np.allclose(self.target, 0.0))
        return [
            wire.set_transform(ROOT, shift),
            wire.set_property(cam, "position", [dx, dz, -dy]),
            wire.set_property(cam, "near", float(self.near)),
            wire.set_property(cam, "fov", float(self.fov)),
            wire.set_property("/Grid", "visible", helpers_shown),
            wire.set_property("/Axes", "visible", helpers_shown),
        ]


def hole_camera(target: np.ndarray, distance: float = 0.07) -> CameraPreset:
    """A close-up on the hole (or any point): the brick fills a good part of the view.

    Args:
        target: world point to look at, e.g. ``env.true_hole``.
        distance: eye distance from the target (m), in (0.005, 5].
    """
    if not isinstance(distance, (int, float)) or not 0.005 < distance <= 5:
        raise ValueError(f"distance must be a number in (0.005, 5] m; got {distance!r}")
    direction = HOLE_VIEW_DIRECTION / np.linalg.norm(HOLE_VIEW_DIRECTION)
    return CameraPreset(tuple(float(x) for x in target), tuple(float(x) for x in distance * direction))


def overview_camera(target: np.ndarray = (0.25, 0.0, 0.3), distance: float = 1.4) -> CameraPreset:
    """The whole arm and table in view.

    Args:
        target: world point to look at.
        distance: eye distance from the target (m), in (0.005, 5].
    """
    if not isinstance(distance, (int, float)) or not 0.005 < distance <= 5:
        raise ValueError(f"distance must be a number in (0.005, 5] m; got {distance!r}")
    direction = np.array([0.8, -1.0, 0.6])
    return CameraPreset(
        tuple(float(x) for x in target),
        tuple(float(x) for x in distance * direction / np.linalg.norm(direction)),
        near=0.01,
    )
