"""Live 3D view of MuJoCo scenes in the browser with meshcat, and HTML replays.

Quick use::

    from gddpg.viz import LiveView, record_replay
    env = LiveView(gddpg.make_env("lego-2x2"), fps=30)   # prints nothing; env.url is the page
    ...                                                  # step as usual: the browser follows
    rec = record_replay(gddpg.make_env("lego-2x2"), policy, seed=0)
    rec.save_html("runs/replay.html")                    # offline, double-click to open

Modules: :mod:`~gddpg.viz.scene` (model -> nodes), :mod:`~gddpg.viz.frame`
(one instant), :mod:`~gddpg.viz.overlays`, :mod:`~gddpg.viz.objects`
(three.js objects), :mod:`~gddpg.viz.camera`, :mod:`~gddpg.viz.wire`
(msgpack), :mod:`~gddpg.viz.server` (the meshcat process),
:mod:`~gddpg.viz.viewer` (live), :mod:`~gddpg.viz.replay` (HTML export),
:mod:`~gddpg.viz.live` (Gymnasium wrapper), :mod:`~gddpg.viz.notebook`.
Importing this package does not import meshcat; drawing does.

Imports of gddpg: none.
Never imports: torch.
"""

from __future__ import annotations

from gddpg.viz.camera import CameraPreset, hole_camera, overview_camera
from gddpg.viz.frame import Frame, capture
from gddpg.viz.live import LiveView
from gddpg.viz.overlays import OverlayOptions
from gddpg.viz.replay import Recording, record_replay
from gddpg.viz.scene import SceneModel
from gddpg.viz.server import ServerError
from gddpg.viz.viewer import MeshcatViewer


def meshcat_available() -> bool:
    """Whether meshcat is installed (the viewer and the HTML export need it; the env does not)."""
    import importlib.util

    return importlib.util.find_spec("meshcat") is not None


__all__ = [
    "CameraPreset",
    "Frame",
    "LiveView",
    "MeshcatViewer",
    "OverlayOptions",
    "Recording",
    "SceneModel",
    "ServerError",
    "capture",
    "hole_camera",
    "meshcat_available",
    "overview_camera",
    "record_replay",
]
