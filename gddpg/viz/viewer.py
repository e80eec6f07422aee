"""The live meshcat viewer: a MuJoCo model mirrored in the browser, updated by frames.

After the scene is built once, :meth:`MeshcatViewer.draw` sends only what
changed: body poses (one transform per moving body) and overlay transforms,
plus visibility flips and, a few times a second, the readout panel. Sending
never waits for the server (see :mod:`gddpg.viz.server`).
"""

from __future__ import annotations

import time
from typing import Any

import mujoco
import numpy as np

from gddpg.viz import notebook, wire
from gddpg.viz.camera import CameraPreset
from gddpg.viz.frame import Frame, capture, readout_text
from gddpg.viz.objects import scene_commands, text_panel
from gddpg.viz.overlays import READOUT_PATH, OverlayOptions, overlay_states
from gddpg.viz.scene import DEFAULT_GROUPS, SceneModel
from gddpg.viz.server import ServerProcess

READOUT_OFFSET = np.array([-0.03, 0.0, 0.012])  # the readout panel, relative to the true hole (m): in the close-up
READOUT_SIZE = 0.04  # panel side (m)


class MeshcatViewer:
    """A live 3D view of a MuJoCo model in the browser (starts its own meshcat server).

    Args:
        model: the MuJoCo model to mirror (any: box, sphere, capsule,
            cylinder, ellipsoid, plane and mesh geoms are drawn).
        data: MjData giving the initial poses; None uses the model's default pose.
        port: HTTP port in [1, 65535]; None takes the first free one from 7000.
        host: interface the server listens on.
        overlays: which overlays to draw (default: all); see :class:`OverlayOptions`.
        camera: initial camera, or None for meshcat's default.
        groups: geom groups to mirror, integers in [0, 5].
        readout_hz: readout panel refreshes per second, in [0, 30] (0: never).
        start_timeout: seconds to wait for the server, > 0.
        max_pending: unacknowledged batches (frames) at which new frames are dropped, >= 1.
        print_url: print the viewer URL once started.
        server: an object with ServerProcess's ``send``/``close``/``web_url``/``dropped``
            to use instead of starting one (tests record the messages); None starts a server.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData | None = None,
        *,
        port: int | None = None,
        host: str = "127.0.0.1",
        overlays: OverlayOptions | None = None,
        camera: CameraPreset | None = None,
        groups: tuple[int, ...] = DEFAULT_GROUPS,
        readout_hz: float = 2.0,
        start_timeout: float = 30.0,
        max_pending: int = 100,
        print_url: bool = False,
        server: Any = None,
    ):
        if not isinstance(readout_hz, (int, float)) or not 0 <= readout_hz <= 30:
            raise ValueError(f"readout_hz must be a number in [0, 30] per second; got {readout_hz!r}")
        self.scene = SceneModel(model, groups)
        self.overlays = overlays if overlays is not None else OverlayOptions()
        self.readout_period = 1.0 / readout_hz if readout_hz > 0 else float("inf")
        if data is None:
            data = mujoco.MjData(model)
            mujoco.mj_forward(model, data)
        # Build the scene first: a missing meshcat fails here, before any process starts.
        setup = scene_commands(self.scene, self.scene.body_matrices(data, np.arange(model.nbody)), self.overlays)
        self.server = server if server is not None else ServerProcess(port, host, start_timeout, max_pending)
        self._body_packer = wire.TransformPacker([self.scene.body_paths[b] for b in self.scene.moving_ids])
        self._overlay_paths: list[str] = []
        self._overlay_packer: wire.TransformPacker | None = None
        self._last_bodies: np.ndarray | None = None
        self._last_overlay: dict[str, np.ndarray] = {}
        self._last_visible: dict[str, bool] = {}
        self._last_readout = ("", 0.0)
        self.frames_drawn = 0
        self._send(setup, force=True)
        if camera is not None:
            self.set_camera(camera)
        if print_url:
            print(f"meshcat viewer: {self.url}", flush=True)

    # ----- plumbing -----------------------------------------------------------
    def _send(self, commands: list[dict[str, Any]], force: bool = False) -> bool:
        return self.server.send([(c["type"], c["path"], wire.pack(c)) for c in commands], force=force)

    @property
    def url(self) -> str:
        """The viewer page; open it in a browser on this machine."""
        return self.server.web_url

    @property
    def frames_dropped(self) -> int:
        """Frames skipped because the server (or a slow browser) was behind."""
        return self.server.dropped

    # ----- drawing ------------------------------------------------------------
    def set_camera(self, camera: CameraPreset) -> None:
        """Move the orbit camera (the user can still orbit from there).

        Args:
            camera: the preset, e.g. :func:`gddpg.viz.camera.hole_camera`.
        """
        if not isinstance(camera, CameraPreset):
            raise ValueError(f"camera must be a CameraPreset; got {type(camera).__name__}")
        self._send(camera.commands(), force=True)

    def update(
        self, data: mujoco.MjData, env: Any = None, info: dict | None = None, peak_force: float | None = None
    ) -> bool:
        """Capture ``data`` (and the env's overlays) and draw it; False if the frame was dropped.

        Args:
            data: MjData of the mirrored model, kinematics current.
            env: an AssemblyEnv-like object for the F/T arrow and hole frames, or None.
            info: the last step's info dict, for the readouts.
            peak_force: the episode's largest contact force so far (N), for the readouts.
        """
        return self.draw(capture(self.scene, data, env, info, peak_force))

    def draw(self, frame: Frame) -> bool:
        """Send what changed since the last frame; False if dropped (the server is behind).

        Args:
            frame: from :func:`gddpg.viz.frame.capture`.
        """
        messages: list[tuple[str, str, bytes]] = []
        mats = np.zeros((len(frame.body_pos), 4, 4))
        mats[:, :3, :3] = frame.body_mat
        mats[:, :3, 3] = frame.body_pos
        mats[:, 3, 3] = 1.0
        flat = mats.reshape(len(mats), 16)
        rows = (
            np.arange(len(flat))
            if self._last_bodies is None
            else np.flatnonzero(np.any(flat != self._last_bodies, axis=1))
        )
        for r, data in zip(rows, self._body_packer.pack(mats[rows], rows), strict=True):
            messages.append(("set_transform", self._body_packer.paths[r], data))

        states = overlay_states(frame, self.overlays)
        if self._overlay_packer is None:
            self._overlay_paths = list(states)
            self._overlay_packer = wire.TransformPacker(self._overlay_paths)
        changed, changed_rows, shown = [], [], {}
        for i, path in enumerate(self._overlay_paths):
            state = states[path]
            if state.visible != self._last_visible.get(path):
                messages.append(
                    ("set_property", path, wire.pack(wire.set_property(path, "visible", bool(state.visible))))
                )
            if not state.visible:
                continue  # a hidden node's pose does not matter
            m = shown[path] = state.matrix()
            last = self._last_overlay.get(path)
            if last is None or not np.array_equal(last, m):
                changed.append(m)
                changed_rows.append(i)
        if changed:
            for r, data in zip(
                changed_rows, self._overlay_packer.pack(np.array(changed), np.array(changed_rows)), strict=True
            ):
                messages.append(("set_transform", self._overlay_paths[r], data))

        readout = self._readout_commands(frame)
        messages += [(c["type"], c["path"], wire.pack(c)) for c in readout]
        if not self.server.send(messages):
            return False
        self._last_bodies = flat
        for path in self._overlay_paths:
            self._last_visible[path] = states[path].visible
        self._last_overlay.update(shown)
        if readout:
            self._last_readout = (readout_text(frame.readouts), time.monotonic())
        self.frames_drawn += 1
        return True

    def _readout_commands(self, frame: Frame) -> list[dict[str, Any]]:
        if not self.overlays.readouts or not frame.readouts:
            return []
        text = readout_text(frame.readouts)
        last_text, last_time = self._last_readout
        if text == last_text or time.monotonic() - last_time < self.readout_period:
            return []
        anchor = frame.true_hole if frame.true_hole is not None else np.zeros(3)
        pose = np.eye(4)
        pose[:3, 3] = anchor + READOUT_OFFSET
        return [
            wire.set_object(READOUT_PATH, text_panel(text, READOUT_SIZE, READOUT_SIZE)),
            wire.set_transform(READOUT_PATH, pose),
        ]

    # ----- notebook and static ------------------------------------------------
    def static_html(self, timeout: float = 10.0) -> str:
        """A self-contained HTML page of the scene as it is now (meshcat's own snapshot).

        Args:
            timeout: seconds to wait for the server, > 0.
        """
        return self.server.request(b"get_scene", timeout).decode("utf-8")

    def show(self, height: int = 420, mode: str = "auto"):
        """Display inline in Jupyter: an iframe to the live server, or the static snapshot.

        Args:
            height: pixels, in [100, 4000].
            mode: "iframe" (live; the browser must reach this machine), "static"
                (a snapshot that needs no kernel), or "auto" (static when the
                kernel looks remote or ``GDDPG_VIZ_STATIC=1``).
        """
        mode = notebook.check_mode(mode)
        if mode == "static" or (mode == "auto" and notebook.prefer_static()):
            return notebook.display_html(notebook.srcdoc_markup(self.static_html(), height))
        return notebook.display_html(notebook.iframe_markup(self.url, height))

    def close(self) -> None:
        """Stop the server (idempotent); the browser page stops updating."""
        self.server.close()

    def __enter__(self) -> MeshcatViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"MeshcatViewer({self.url}, {len(self.scene.geoms)} geoms, {len(self.scene.moving_ids)} moving bodies)"
