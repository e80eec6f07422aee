"""Record an episode and export it as a self-contained HTML replay (a meshcat animation).

The page embeds meshcat's viewer script (shipped in the pip package), the
scene's commands and one animation whose tracks hold every recorded frame:
it opens offline by double-click, and :meth:`Recording.show` embeds it in a
notebook so the replay survives without a kernel. No server is needed to
record or export.
"""

from __future__ import annotations

import base64
import html as _html
import importlib.util
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from gddpg.viz import notebook, wire
from gddpg.viz.camera import CameraPreset
from gddpg.viz.frame import Frame, capture, readout_text
from gddpg.viz.objects import scene_commands
from gddpg.viz.overlays import OverlayOptions, overlay_states
from gddpg.viz.scene import DEFAULT_GROUPS, SceneModel

MAX_FRAMES = 200_000


def viewer_script() -> str:
    """meshcat's bundled viewer (``main.min.js``) as text, read from the installed package."""
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("exporting a replay needs meshcat (pip install 'gddpg[viz]' or meshcat>=0.3.2)")
    path = Path(list(spec.submodule_search_locations)[0]) / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def _check_speed(speed: float) -> float:
    if not isinstance(speed, (int, float)) or isinstance(speed, bool) or not 1e-3 <= speed <= 1e3:
        raise ValueError(f"speed must be a number in [0.001, 1000] (playback / real time); got {speed!r}")
    return float(speed)


def _track(name: str, jstype: str, times: list[float], values: list[Any]) -> dict[str, Any]:
    return {
        "name": f".{name}",
        "type": jstype,
        "keys": [{"time": t, "value": v} for t, v in zip(times, values, strict=True)],
    }


def _varies(values: np.ndarray) -> bool:
    return bool(np.any(values != values[:1]))


class Recording:
    """Frames of one episode, exported as a meshcat animation.

    Args:
        model: the MuJoCo model (or a :class:`SceneModel` of it).
        data: MjData whose current poses give the static bodies; None uses the
            model's default pose.
        overlays: overlays to draw (default: all).
        camera: the camera the replay opens with (e.g. ``hole_camera(env.true_hole)``).
        title: shown above the scene.
        max_frames: stop recording after this many frames, in [1, 200000].
        groups: geom groups to mirror (when ``model`` is an MjModel).
    """

    def __init__(
        self,
        model: mujoco.MjModel | SceneModel,
        data: mujoco.MjData | None = None,
        *,
        overlays: OverlayOptions | None = None,
        camera: CameraPreset | None = None,
        title: str = "gddpg replay",
        max_frames: int = 20_000,
        groups: tuple[int, ...] = DEFAULT_GROUPS,
    ):
        self.scene = model if isinstance(model, SceneModel) else SceneModel(model, groups)
        if not isinstance(max_frames, int) or isinstance(max_frames, bool) or not 1 <= max_frames <= MAX_FRAMES:
            raise ValueError(f"max_frames must be an integer in [1, {MAX_FRAMES}]; got {max_frames!r}")
        if camera is not None and not isinstance(camera, CameraPreset):
            raise ValueError(f"camera must be a CameraPreset or None; got {type(camera).__name__}")
        m = self.scene.model
        if data is None:
            data = mujoco.MjData(m)
            mujoco.mj_forward(m, data)
        self.overlays = overlays if overlays is not None else OverlayOptions()
        self.camera = camera
        self.title = str(title)
        self.max_frames = max_frames
        self._body_matrices = self.scene.body_matrices(data, np.arange(m.nbody))
        self.frames: list[Frame] = []
        self.summary: dict[str, Any] = {}  # free-form facts shown under the title (success, steps, ...)

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def n_frames(self) -> int:
        """Frames recorded (each becomes one key of every animation track)."""
        return len(self.frames)

    def add(self, frame: Frame) -> bool:
        """Append a frame; False (and nothing stored) once ``max_frames`` is reached.

        Args:
            frame: from :func:`gddpg.viz.frame.capture` on this recording's scene.
        """
        if len(self.frames) >= self.max_frames:
            return False
        if len(frame.body_pos) != len(self.scene.moving_ids):
            raise ValueError(
                f"frame has {len(frame.body_pos)} moving bodies, this scene {len(self.scene.moving_ids)}: "
                "capture it with recording.scene"
            )
        self.frames.append(frame)
        return True

    def capture(
        self, data: mujoco.MjData, env: Any = None, info: dict | None = None, peak_force: float | None = None
    ) -> bool:
        """Capture ``data`` (see :func:`gddpg.viz.frame.capture`) and append it.

        Args:
            data: MjData of the recorded model.
            env: an AssemblyEnv-like object (F/T arrow, hole frames) or None.
            info: the step's info dict (readouts).
            peak_force: the episode's largest contact force so far, N.
        """
        return self.add(capture(self.scene, data, env, info, peak_force))

    # ----- export -------------------------------------------------------------
    def _times(self, speed: float) -> list[float]:
        t0 = self.frames[0].time
        times = [(f.time - t0) / speed for f in self.frames]
        # Equal sim times (e.g. reset then a zero-length step) would make a track ill-formed.
        for i in range(1, len(times)):
            if times[i] <= times[i - 1]:
                times[i] = times[i - 1] + 1e-4
        return times

    def animation_command(self, speed: float = 1.0, loop: bool = True) -> dict[str, Any]:
        """The ``set_animation`` command: one clip per moving node, one key per frame.

        Args:
            speed: playback speed relative to simulated time, in [0.001, 1000].
            loop: repeat forever (else play once and hold the last frame).
        """
        speed = _check_speed(speed)
        if not self.frames:
            raise ValueError("the recording has no frames: capture at least one before exporting")
        times = self._times(speed)
        clips = []
        for i, b in enumerate(self.scene.moving_ids):
            pos = np.array([f.body_pos[i] for f in self.frames])
            quat = np.array([f.body_quat[i] for f in self.frames])
            tracks = [
                _track("position", "vector3", times, pos.tolist()),
                _track("quaternion", "quaternion", times, quat[:, [1, 2, 3, 0]].tolist()),  # three.js: x y z w
            ]
            clips.append({"path": self.scene.body_paths[b], "clip": {"fps": 1.0, "name": "default", "tracks": tracks}})
        states = [overlay_states(f, self.overlays) for f in self.frames]
        for path in states[0] if states else []:
            pos = np.array([s[path].position for s in states])
            quat = np.array([s[path].quaternion for s in states])
            scale = np.array([s[path].scale for s in states])
            vis = np.array([s[path].visible for s in states])
            tracks = []
            # Only what changes gets a track; the rest is set once in the scene.
            if _varies(pos):
                tracks.append(_track("position", "vector3", times, pos.tolist()))
            if _varies(quat):
                tracks.append(_track("quaternion", "quaternion", times, quat[:, [1, 2, 3, 0]].tolist()))
            if _varies(scale):
                tracks.append(_track("scale", "vector3", times, scale.tolist()))
            if _varies(vis):
                tracks.append(_track("visible", "bool", times, [bool(v) for v in vis]))
            if tracks:
                clips.append({"path": path, "clip": {"fps": 1.0, "name": "default", "tracks": tracks}})
        repetitions = math.inf if loop else 1
        return {
            "type": "set_animation",
            "path": "",
            "animations": clips,
            "options": {"play": True, "repetitions": repetitions},
        }

    def commands(self, speed: float = 1.0, loop: bool = True) -> list[dict[str, Any]]:
        """Every command of the replay: scene, first-frame state, camera, animation.

        Args:
            speed: playback speed relative to simulated time, in [0.001, 1000].
            loop: repeat forever.
        """
        anim = self.animation_command(speed, loop)
        first = self.frames[0]
        mats = self._body_matrices.copy()
        mats[self.scene.moving_ids, :3, :3] = first.body_mat
        mats[self.scene.moving_ids, :3, 3] = first.body_pos
        cmds = scene_commands(self.scene, mats, self.overlays)
        for path, state in overlay_states(first, self.overlays).items():
            cmds.append(wire.set_transform(path, state.matrix()))
            cmds.append(wire.set_property(path, "visible", bool(state.visible)))
        if self.camera is not None:
            cmds += self.camera.commands()
        cmds.append(anim)
        return cmds

    def to_html(self, speed: float = 1.0, loop: bool = True) -> str:
        """The self-contained replay page (no network, no server).

        Args:
            speed: playback speed relative to simulated time, in [0.001, 1000].
            loop: repeat forever.
        """
        cmds = self.commands(speed, loop)
        encoded = [base64.b64encode(wire.pack(c)).decode("ascii") for c in cmds]
        times = self._times(_check_speed(speed))
        readouts = [readout_text(f.readouts) for f in self.frames] if self.overlays.readouts else []
        meta = {
            "frames": self.n_frames,
            "duration_s": times[-1] if times else 0.0,
            "sim_duration_s": self.frames[-1].time - self.frames[0].time,
            "speed": speed,
            "times": times,
            "readouts": readouts,
            "summary": self.summary,
        }
        caption = " · ".join([self.title] + [f"{k} {v}" for k, v in self.summary.items()])
        script = viewer_script().replace("</script", "<\\/script")
        return _PAGE.format(
            title=_html.escape(self.title),
            caption=_html.escape(caption),
            viewer=script,
            commands=json.dumps(encoded),
            meta=json.dumps(meta).replace("</", "<\\/"),
        )

    def save_html(self, path: str | Path, speed: float = 1.0, loop: bool = True) -> Path:
        """Write :meth:`to_html` to ``path`` (parent folders created); returns the path.

        Args:
            path: output file, e.g. ``runs/demo/replay.html``.
            speed: playback speed relative to simulated time, in [0.001, 1000].
            loop: repeat forever.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.to_html(speed, loop), encoding="utf-8")
        return path

    def show(self, height: int = 420, speed: float = 1.0):
        """The replay inline in a notebook (an iframe with the page inside: no kernel needed later).

        Args:
            height: pixels, in [100, 4000].
            speed: playback speed relative to simulated time, in [0.001, 1000].
        """
        return notebook.display_html(notebook.srcdoc_markup(self.to_html(speed), height))


def record_replay(
    env: Any,
    policy: Callable[[np.ndarray], np.ndarray],
    seed: int | None = None,
    *,
    overlays: OverlayOptions | None = None,
    camera: CameraPreset | str | None = "hole",
    title: str | None = None,
) -> Recording:
    """Run one episode of ``policy`` on ``env`` and record every control step.

    Args:
        env: an :class:`gddpg.sim.env.AssemblyEnv` (or any env whose ``unwrapped``
            has ``model`` and ``data``).
        policy: observation -> action; its ``reset()`` is called if present.
        seed: reset seed.
        overlays: overlays to draw (default: all).
        camera: a preset, "hole" (close on the true hole), "overview", or None.
        title: page title (default: the task name).
    """
    from gddpg.viz.camera import hole_camera, overview_camera

    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    if camera == "hole":
        camera = hole_camera(getattr(base, "true_hole", np.zeros(3)))
    elif camera == "overview":
        camera = overview_camera()
    elif camera is not None and not isinstance(camera, CameraPreset):
        raise ValueError(f"camera must be a CameraPreset, 'hole', 'overview' or None; got {camera!r}")
    rec = Recording(
        base.model,
        base.data,
        overlays=overlays,
        camera=camera,
        title=title or f"gddpg replay: {getattr(base, 'task', 'episode')}",
    )
    peak = float(info.get("contact_force", 0.0))
    rec.capture(base.data, base, info, peak)
    done, steps = False, 0
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        peak = max(peak, float(info.get("contact_force", 0.0)))
        rec.capture(base.data, base, info, peak)
        steps += 1
        done = terminated or truncated
    rec.summary = {"steps": steps, "success": bool(info.get("success", False)), "peak force": f"{peak:.1f} N"}
    if "insertion_depth" in info:
        rec.summary["final depth"] = f"{1e3 * info['insertion_depth']:.2f} mm"
    return rec


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
 body {{ margin: 0; font-family: sans-serif; }}
 #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
 #gddpg-caption, #gddpg-readout {{ position: absolute; left: 8px; color: #fff; background: rgba(0,0,0,0.45);
   padding: 3px 8px; border-radius: 4px; font-size: 13px; pointer-events: none; }}
 #gddpg-caption {{ top: 8px; }}
 #gddpg-readout {{ top: 36px; font-family: monospace; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="gddpg-caption">{caption}</div>
<div id="gddpg-readout"></div>
<script>{viewer}</script>
<script id="gddpg-meta" type="application/json">{meta}</script>
<script id="gddpg-commands" type="application/json">{commands}</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  var commands = JSON.parse(document.getElementById("gddpg-commands").textContent);
  var meta = JSON.parse(document.getElementById("gddpg-meta").textContent);
  commands.forEach(function (b64) {{
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }});
  window.viewer = viewer;
  var out = document.getElementById("gddpg-readout");
  if (!meta.readouts.length) {{ out.style.display = "none"; return; }}
  function tick() {{
    // The readout of the last frame at or before the animation's time.
    var t = viewer.animator.time, lo = 0, hi = meta.times.length - 1;
    while (lo < hi) {{ var mid = (lo + hi + 1) >> 1; if (meta.times[mid] <= t + 1e-9) lo = mid; else hi = mid - 1; }}
    out.textContent = "t " + (meta.times[lo] * meta.speed).toFixed(2) + " s  " + meta.readouts[lo];
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
</body>
</html>
"""
