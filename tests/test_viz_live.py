"""Live mode: throttling, switching off, overlays, the server's ports and clean-up."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

import gddpg
from gddpg.sim.scripted import ScriptedInsertion

pytest.importorskip("meshcat")

from gddpg.viz import LiveView, MeshcatViewer, OverlayOptions, ServerError, hole_camera, wire  # noqa: E402
from gddpg.viz.overlays import FORCE_PATH, HOLE_NOMINAL, quat_y_to  # noqa: E402
from gddpg.viz.server import ServerProcess  # noqa: E402


class RecordingServer:
    web_url = "http://127.0.0.1:0/static/"
    dropped = 0

    def __init__(self):
        self.messages = []

    def send(self, messages, force=False):
        self.messages += messages
        return True

    def close(self):
        pass


def stub_viewer(env, **kw):
    return MeshcatViewer(env.unwrapped.model, env.unwrapped.data, server=RecordingServer(), **kw)


def test_frame_rate_cap_limits_draws():
    base = gddpg.make_env("lego-2x2", horizon=100_000)
    env = LiveView(base, viewer=stub_viewer(base), fps=4.0)
    env.reset(seed=0)
    start = time.perf_counter()
    steps = 0
    while time.perf_counter() - start < 0.6:
        env.step(np.zeros(env.action_space.shape))
        steps += 1
    elapsed = time.perf_counter() - start
    # The reset frame, then at most 4 per second (plus one for rounding).
    assert env.viewer.frames_drawn <= 2 + 4 * elapsed
    assert steps > env.viewer.frames_drawn


def test_realtime_paces_to_simulated_time():
    base = gddpg.make_env("lego-2x2", horizon=5)
    env = LiveView(base, viewer=stub_viewer(base), realtime=True, speed=2.0)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(5):
        env.step(np.zeros(env.action_space.shape))
    # 5 steps of 0.04 s at twice real time: at least 0.1 s of wall time.
    assert time.perf_counter() - start >= 5 * base.control_dt / 2 - 1e-3


def test_overlays_follow_the_insertion():
    base = gddpg.make_env("lego-2x2", hole_offset=0.002, horizon=250)  # long enough to reach contact
    viewer = stub_viewer(base)
    env = LiveView(base, viewer=viewer, fps=None)
    policy = ScriptedInsertion(base)
    obs, _ = env.reset(seed=1)
    policy.reset()
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs))
        done = term or trunc
    props = [wire.unpack(d) for k, _, d in viewer.server.messages if k == "set_property"]
    shown = {(p["path"], p["value"]) for p in props if p["property"] == "visible"}
    assert (HOLE_NOMINAL, True) in shown, "a hole offset shows the nominal frame"
    assert (FORCE_PATH, True) in shown, "contact forces show the arrow"
    assert any("/contacts/c0" in p and v for p, v in shown), "contact points appear"
    panels = [p for k, p, _ in viewer.server.messages if k == "set_object" and p.endswith("readout")]
    assert panels, "the readout panel is drawn"
    assert env.peak_force >= info["contact_force"] > 0


def test_quat_y_to_maps_y_onto_the_direction():
    from gddpg.viz.overlays import NodeState

    for d in (np.array([0.0, 1, 0]), np.array([0.0, -1, 0]), np.array([1.0, 2, -3])):
        m = NodeState(np.zeros(3), quat_y_to(d), np.ones(3), True).matrix()
        np.testing.assert_allclose(m[:3, 1], d / np.linalg.norm(d), atol=1e-12)
        np.testing.assert_allclose(m[:3, :3].T @ m[:3, :3], np.eye(3), atol=1e-12)


def test_bad_options_name_the_option():
    base = gddpg.make_env("lego-2x2")
    with pytest.raises(ValueError, match="fps"):
        LiveView(base, enabled=False, fps=0)
    with pytest.raises(ValueError, match="speed"):
        LiveView(base, enabled=False, speed=1000)
    with pytest.raises(ValueError, match="camera"):
        LiveView(base, enabled=False, camera="top")
    with pytest.raises(ValueError, match="force_scale"):
        OverlayOptions(force_scale=-1.0)
    with pytest.raises(ValueError, match="max_contacts"):
        OverlayOptions(max_contacts=0)
    with pytest.raises(ValueError, match="port"):
        ServerProcess(port=70000)
    with pytest.raises(ValueError, match="readout_hz"):
        MeshcatViewer(base.model, server=RecordingServer(), readout_hz=-1)
    with pytest.raises(ValueError, match="mode"):
        stub_viewer(base).show(mode="window")


def test_busy_port_gives_a_clear_error_and_free_ports_are_found():
    blocker = socket.socket()
    blocker.bind(("127.0.0.1", 0))
    blocker.listen()
    busy = blocker.getsockname()[1]
    try:
        with pytest.raises(ServerError, match=f"port {busy}"):
            ServerProcess(port=busy)
        first = ServerProcess()
        second = ServerProcess()  # the default port is taken by the first: the next free one
        try:
            assert first.port != second.port
            assert first.web_url.startswith("http://127.0.0.1:")
        finally:
            first.close()
            second.close()
        assert not first.alive and not second.alive
    finally:
        blocker.close()


def test_viewer_static_snapshot_and_notebook_markup(monkeypatch):
    base = gddpg.make_env("lego-2x2")
    base.reset(seed=0)
    with MeshcatViewer(base.model, base.data, camera=hole_camera(base.true_hole)) as viewer:
        assert viewer.update(base.data, base)
        page = viewer.static_html()
        assert "MeshCat.Viewer" in page and "fetch(" in page
        monkeypatch.setenv("GDDPG_VIZ_STATIC", "0")
        assert viewer.url in viewer.show(height=300).data
        monkeypatch.setenv("GDDPG_VIZ_STATIC", "1")
        assert "srcdoc=" in viewer.show(height=300).data
        server = viewer.server
    assert not server.alive


def test_a_dropped_server_object_stops_its_process():
    import gc

    server = ServerProcess()
    proc = server.proc
    assert proc.poll() is None
    del server
    gc.collect()
    assert proc.wait(5) is not None, "collecting the object stops the server (a re-run notebook cell leaks nothing)"
