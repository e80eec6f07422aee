"""A Gymnasium wrapper that mirrors every step in the browser, throttled so training barely notices.

``LiveView(env)`` starts a :class:`~gddpg.viz.viewer.MeshcatViewer` and draws
at most ``fps`` frames per wall-clock second (skipped steps cost a clock
read). ``realtime=True`` instead paces the env to simulated time, for
watching a demo. ``enabled=False`` makes the wrapper a pass-through that never
imports meshcat. ``record=True`` also keeps each episode as a
:class:`~gddpg.viz.replay.Recording` (every step) for an HTML replay.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

from gddpg.viz.camera import CameraPreset, hole_camera, overview_camera

CAMERAS = ("hole", "overview", "none")


class LiveView(gym.Wrapper):
    """Mirror an env's MuJoCo state in meshcat as it steps.

    Args:
        env: an :class:`gddpg.sim.env.AssemblyEnv`, or any env whose ``unwrapped``
            has ``model`` and ``data`` (the F/T arrow and hole frames need
            ``wrist_wrench``/``ft_site`` and ``true_hole``/``nominal_hole``).
        viewer: an existing :class:`MeshcatViewer` of the same model; None
            starts one (closed with the wrapper).
        fps: frame-rate cap, frames per wall-clock second, in (0, 240] (default
            25: the env's control rate, so real time looks smooth); None draws
            every step (for measuring the viewer's full cost). Resets and
            episode ends obey the cap too; :meth:`refresh` draws now.
        realtime: sleep so simulated time runs no faster than ``speed`` x wall
            time (for demos; it slows training on purpose).
        speed: real-time factor when ``realtime`` (0.25: four times slower), in [0.01, 100].
        enabled: False: no viewer, no meshcat import, steps pass straight through.
        record: also record each episode (``recording``; the previous one in ``last_recording``).
        camera: "hole" (close on the true hole, set at the first reset),
            "overview", "none", or a :class:`CameraPreset`.
        port: server port for a new viewer (None: first free from 7000).
        viewer_options: more keyword arguments for a new :class:`MeshcatViewer`.
    """

    def __init__(
        self,
        env: gym.Env,
        viewer: Any = None,
        *,
        fps: float | None = 25.0,
        realtime: bool = False,
        speed: float = 1.0,
        enabled: bool = True,
        record: bool = False,
        camera: str | CameraPreset = "hole",
        port: int | None = None,
        viewer_options: dict | None = None,
    ):
        super().__init__(env)
        if fps is not None and (not isinstance(fps, (int, float)) or isinstance(fps, bool) or not 0 < fps <= 240):
            raise ValueError(f"fps must be a number in (0, 240] frames per second; got {fps!r}")
        if not isinstance(speed, (int, float)) or isinstance(speed, bool) or not 0.01 <= speed <= 100:
            raise ValueError(f"speed must be a number in [0.01, 100] (x real time); got {speed!r}")
        if not (isinstance(camera, CameraPreset) or camera in CAMERAS):
            raise ValueError(f"camera must be one of {', '.join(CAMERAS)} or a CameraPreset; got {camera!r}")
        base = env.unwrapped
        if not hasattr(base, "model") or not hasattr(base, "data"):
            raise ValueError("env.unwrapped must have MuJoCo `model` and `data` attributes")
        self.fps = None if fps is None else float(fps)
        self.realtime, self.speed = bool(realtime), float(speed)
        self.enabled, self.record = bool(enabled), bool(record)
        self.camera = camera
        self._camera_set = False
        self._own_viewer = False
        self._scene = None
        self.viewer = viewer
        if self.enabled and viewer is None:
            from gddpg.viz.viewer import MeshcatViewer

            self.viewer = MeshcatViewer(base.model, base.data, port=port, **(viewer_options or {}))
            self._own_viewer = True
        self.recording = None
        self.last_recording = None
        self.peak_force = 0.0
        self.viewer_seconds = 0.0  # wall time spent capturing and sending (the viewer's cost)
        self.frames_drawn = 0  # by this wrapper (a shared viewer counts every wrapper's)
        self._next_draw = 0.0
        self._pace: tuple[float, float] | None = None  # (wall, sim) at the episode start
        self._last_info: dict = {}

    @property
    def url(self) -> str | None:
        """The viewer page, or None when disabled."""
        return self.viewer.url if self.viewer is not None else None

    def _camera_preset(self) -> CameraPreset | None:
        if isinstance(self.camera, CameraPreset):
            return self.camera
        if self.camera == "hole":
            return hole_camera(getattr(self.env.unwrapped, "true_hole", np.zeros(3)))
        if self.camera == "overview":
            return overview_camera()
        return None

    def _show(self, info: dict, force: bool) -> None:
        t0 = time.perf_counter()
        self._last_info = info
        base = self.env.unwrapped
        frame = None
        if self.record and self.recording is not None:
            from gddpg.viz.frame import capture

            frame = capture(self.recording.scene, base.data, base, info, self.peak_force)
            self.recording.add(frame)
        if self.viewer is not None and (force or t0 >= self._next_draw):
            if frame is None:
                from gddpg.viz.frame import capture

                frame = capture(self.viewer.scene, base.data, base, info, self.peak_force)
            self.frames_drawn += bool(self.viewer.draw(frame))
            self._next_draw = t0 + (1.0 / self.fps if self.fps else 0.0)
        self.viewer_seconds += time.perf_counter() - t0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        if not (self.enabled or self.record):
            return obs, info
        base = self.env.unwrapped
        self.peak_force = float(info.get("contact_force", 0.0))
        if self.record:
            from gddpg.viz.replay import Recording

            if self.recording is not None and len(self.recording):
                self.last_recording = self.recording
            title = f"gddpg replay: {getattr(base, 'task', 'episode')}"
            if self._scene is None:
                from gddpg.viz.scene import SceneModel

                self._scene = self.viewer.scene if self.viewer is not None else SceneModel(base.model)
            overlays = self.viewer.overlays if self.viewer is not None else None
            self.recording = Recording(
                self._scene, base.data, overlays=overlays, camera=self._camera_preset(), title=title
            )
        if self.viewer is not None and not self._camera_set:
            preset = self._camera_preset()
            if preset is not None:
                self.viewer.set_camera(preset)
            self._camera_set = True
        self._show(info, force=self.viewer is not None and self.viewer.frames_drawn == 0)
        self._pace = (time.perf_counter(), float(base.data.time))
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not (self.enabled or self.record):
            return obs, reward, terminated, truncated, info
        self.peak_force = max(self.peak_force, float(info.get("contact_force", 0.0)))
        done = terminated or truncated
        self._show(info, force=False)  # even resets and episode ends obey the cap: short episodes must stay cheap
        if done and self.recording is not None:
            self.recording.summary = {
                "success": bool(info.get("success", False)),
                "peak force": f"{self.peak_force:.1f} N",
            }
        if self.realtime and self._pace is not None:
            wall0, sim0 = self._pace
            ahead = (float(self.env.unwrapped.data.time) - sim0) / self.speed - (time.perf_counter() - wall0)
            if ahead > 0:
                time.sleep(ahead)
        return obs, reward, terminated, truncated, info

    def show(self, height: int = 420, mode: str = "auto"):
        """The live view inline in Jupyter (see :meth:`MeshcatViewer.show`); None when disabled.

        Args:
            height: pixels, in [100, 4000].
            mode: "iframe", "static" or "auto".
        """
        return self.viewer.show(height, mode) if self.viewer is not None else None

    def refresh(self) -> bool:
        """Draw the current state now, ignoring the frame-rate cap (e.g. after the last step)."""
        if self.viewer is None:
            return False
        from gddpg.viz.frame import capture

        base = self.env.unwrapped
        return self.viewer.draw(capture(self.viewer.scene, base.data, base, self._last_info, self.peak_force))

    def close(self):
        if self._own_viewer and self.viewer is not None:
            self.viewer.close()
        super().close()
