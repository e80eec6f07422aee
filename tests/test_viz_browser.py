"""A real headless Chromium renders the live viewer and the exported replay: the red brick is on screen.

These fail (never skip) when chromium is missing: ``make test`` installs it
first with ``tests/ensure_chromium.sh``.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import gddpg
from gddpg.sim.scripted import ScriptedInsertion

pytest.importorskip("meshcat")
Image = pytest.importorskip("PIL.Image")

from gddpg.viz import LiveView, record_replay  # noqa: E402

pytestmark = pytest.mark.browser
WIDTH, HEIGHT = 800, 600
MIN_RED_PIXELS = 3000  # the brick covers ~20k pixels in the close-up; an empty page has none


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail(
        "chromium is not installed: run `bash tests/ensure_chromium.sh` (make test does it; it needs root and apt-get)"
    )


# headless with software WebGL, and none of Chromium's own network calls (this machine has no internet)
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def screenshot(url: str, out, profile) -> np.ndarray:
    """Render ``url`` in headless Chromium (software WebGL) and return the RGB pixels."""
    args = [
        chromium(),
        *FLAGS,
        f"--screenshot={out}",
        f"--window-size={WIDTH},{HEIGHT}",
        "--virtual-time-budget=5000",
        f"--user-data-dir={profile}",
        url,
    ]
    run = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and out.exists(), f"chromium failed ({run.returncode}): {run.stderr[-2000:]}"
    return np.asarray(Image.open(out).convert("RGB"), dtype=np.int32)


def brick_pixels(img: np.ndarray) -> int:
    """Pixels of the brick's red (0.85, 0.10, 0.10) under any lighting: red dominant and not dark."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((r > 90) & (r > 2.2 * g) & (r > 2.2 * b)))


def assert_scene_shown(img: np.ndarray) -> None:
    assert img.shape[:2] == (HEIGHT, WIDTH)
    red = brick_pixels(img)
    assert red > MIN_RED_PIXELS, f"only {red} brick-red pixels: the brick is not in view"
    # Not a background-only page: many distinct colours (shaded geometry), not a gradient.
    colours = len(np.unique((img // 16).reshape(-1, 3), axis=0))
    assert colours > 20, f"only {colours} colour bins: the scene did not render"


def test_live_viewer_renders_the_brick_in_chromium(tmp_path):
    env = LiveView(gddpg.make_env("lego-2x2", hole_offset=0.001), fps=None)
    try:
        policy = ScriptedInsertion(env.unwrapped)
        obs, _ = env.reset(seed=0)
        policy.reset()
        for _ in range(40):
            obs, *_ = env.step(policy(obs))
        assert env.viewer.frames_drawn == 41 and env.viewer.frames_dropped == 0
        assert env.viewer.server.flush(10.0), "the server acknowledged every frame"
        img = screenshot(env.url, tmp_path / "live.png", tmp_path / "profile-live")
        assert_scene_shown(img)
    finally:
        env.close()
    assert not env.viewer.server.alive, "closing the wrapper stops the server"


def test_exported_replay_renders_the_brick_in_chromium(tmp_path):
    env = gddpg.make_env("lego-2x2", horizon=60, hole_offset=0.001)
    rec = record_replay(env, ScriptedInsertion(env), seed=0)
    path = rec.save_html(tmp_path / "replay.html", loop=False)  # a looping page keeps headless Chromium rendering
    img = screenshot(path.as_uri(), tmp_path / "replay.png", tmp_path / "profile-replay")
    assert_scene_shown(img)
