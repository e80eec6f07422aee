"""HTML replay export: self-contained, and the animation holds every recorded frame."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import numpy as np
import pytest

import gddpg
from gddpg.sim.scripted import ScriptedInsertion

pytest.importorskip("meshcat")

from gddpg.viz import LiveView, Recording, hole_camera, record_replay, wire  # noqa: E402


def replay_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a replay page, decoded."""
    match = re.search(r'<script id="gddpg-commands" type="application/json">(.*?)</script>', page, re.S)
    assert match, "the page embeds its commands"
    return [wire.unpack(base64.b64decode(c)) for c in json.loads(match.group(1))]


def replay_meta(page: str) -> dict:
    match = re.search(r'<script id="gddpg-meta" type="application/json">(.*?)</script>', page, re.S)
    return json.loads(match.group(1))


@pytest.fixture(scope="module")
def recording():
    env = gddpg.make_env("lego-2x2", hole_offset=0.001, horizon=250)  # a full scripted insertion: contacts happen
    return record_replay(env, ScriptedInsertion(env), seed=3)


def test_html_has_the_animation_with_every_recorded_frame(recording, tmp_path):
    assert recording.n_frames == recording.summary["steps"] + 1  # the reset plus every step
    path = recording.save_html(tmp_path / "replay.html")
    page = path.read_text()
    commands = replay_commands(page)
    anims = [c for c in commands if c["type"] == "set_animation"]
    assert len(anims) == 1 and commands[-1] is anims[0], "one animation, applied after the scene exists"
    clips = {a["path"]: a["clip"] for a in anims[0]["animations"]}
    scene = recording.scene
    for b in scene.moving_ids:
        tracks = {t["name"]: t for t in clips[scene.body_paths[b]]["tracks"]}
        assert set(tracks) == {".position", ".quaternion"}
        assert all(len(t["keys"]) == recording.n_frames for t in tracks.values())
    for clip in clips.values():
        for track in clip["tracks"]:
            assert len(track["keys"]) == recording.n_frames
            times = [k["time"] for k in track["keys"]]
            assert times == sorted(times) and len(set(times)) == len(times)
    # The last key of the part's body is the last recorded pose (quaternion as x y z w).
    last = recording.frames[-1]
    i = len(scene.moving_ids) - 1
    keys = {t["name"]: t["keys"] for t in clips[scene.body_paths[scene.moving_ids[i]]]["tracks"]}
    np.testing.assert_allclose(keys[".position"][-1]["value"], last.body_pos[i])
    np.testing.assert_allclose(keys[".quaternion"][-1]["value"], last.body_quat[i][[1, 2, 3, 0]])
    # Overlays animate too: the contacts appear, the hole offset shows the nominal frame.
    assert any(".visible" in {t["name"] for t in c["tracks"]} for p, c in clips.items() if "/contacts/" in p)
    nominal = [c for c in commands if c["type"] == "set_property" and c["path"].endswith("hole_nominal")]
    assert nominal[-1]["value"] is True
    meta = replay_meta(page)
    assert meta["frames"] == recording.n_frames and len(meta["readouts"]) == recording.n_frames
    assert meta["summary"]["steps"] == recording.n_frames - 1 and "success" in meta["summary"]


def test_html_is_self_contained(recording):
    page = recording.to_html(speed=0.5, loop=False)
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    assert not re.search(r"<script[^>]+src=", page), "no external scripts: works offline"
    assert not re.search(r"""(src|href)=["']https?://""", page)
    commands = replay_commands(page)
    anim = commands[-1]
    assert anim["options"]["repetitions"] == 1
    keys = anim["animations"][0]["clip"]["tracks"][0]["keys"]
    sim = recording.frames[-1].time - recording.frames[0].time
    assert keys[-1]["time"] == pytest.approx(sim / 0.5)  # half speed: twice as long
    markup = recording.show(height=300).data
    assert markup.startswith("<div") and "srcdoc=" in markup and "&lt;script" in markup


def test_recording_rejects_bad_input(recording):
    with pytest.raises(ValueError, match="speed"):
        recording.to_html(speed=0)
    with pytest.raises(ValueError, match="max_frames"):
        Recording(recording.scene, max_frames=0)
    empty = Recording(recording.scene)
    with pytest.raises(ValueError, match="no frames"):
        empty.to_html()
    with pytest.raises(ValueError, match="distance"):
        hole_camera(np.zeros(3), distance=-1)
    capped = Recording(recording.scene, max_frames=2)
    assert [capped.add(f) for f in recording.frames[:3]] == [True, True, False]


def test_liveview_records_without_a_viewer():
    env = LiveView(gddpg.make_env("lego-2x2", horizon=8), enabled=False, record=True)
    policy = ScriptedInsertion(env.unwrapped)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(policy(obs))
            done = term or trunc
    assert env.viewer is None and env.url is None
    assert env.recording.n_frames == 9 and env.last_recording.n_frames == 9
    assert replay_commands(env.recording.to_html())[-1]["type"] == "set_animation"


def test_package_and_env_work_without_meshcat():
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('meshcat', 'umsgpack', 'zmq'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import gddpg, gddpg.viz\n"
        "from gddpg.viz import LiveView\n"
        "env = LiveView(gddpg.make_env('lego-2x2', horizon=3), enabled=False)\n"
        "env.reset(seed=0)\n"
        "env.step(env.action_space.sample())\n"
        "try:\n"
        "    LiveView(gddpg.make_env('lego-2x2'))\n"
        "except ImportError as e:\n"
        "    print('clear:', e)\n"
        "print('ok', 'meshcat' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ok False" in out.stdout
    assert "clear:" in out.stdout and "gddpg[viz]" in out.stdout
