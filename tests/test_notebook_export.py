"""Notebooks 00, 03 and 06, executed in fast mode and exported to HTML, read offline in headless Chromium.

The exported page typesets its equations with the machine's MathJax (no raw ``$...$`` left in the text), and
the self-contained replay embedded in it draws the brick. Fails (never skips) when chromium or a local
MathJax is missing: ``make test`` installs chromium (tests/ensure_chromium.sh); MathJax is Debian's libjs-mathjax.
"""

from __future__ import annotations

import html
import json
import re
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from gddpg.course.export import execute, export_html, local_mathjax

pytest.importorskip("meshcat")
from test_viz_browser import FLAGS, assert_scene_shown, chromium, screenshot  # noqa: E402  (the same Chromium flags and pixel test)

pytestmark = [pytest.mark.browser, pytest.mark.slow]
NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
RAW_MATH = re.compile(r"\$[^$\n]{1,200}\$")


class _Text(HTMLParser):
    """The page's visible prose: text outside script, style, code, pre, svg and textarea; and the MathJax elements."""

    SKIP = {"script", "style", "code", "pre", "svg", "textarea"}

    def __init__(self):
        super().__init__()
        self.depth, self.parts, self.mathjax = 0, [], 0

    def handle_starttag(self, tag, attrs):
        if tag in self.SKIP:
            self.depth += 1
        if any(k == "class" and v and "MathJax" in v for k, v in attrs):
            self.mathjax += 1

    def handle_endtag(self, tag):
        if tag in self.SKIP and self.depth:
            self.depth -= 1

    def handle_data(self, data):
        if not self.depth:
            self.parts.append(data)


def rendered_dom(path: Path, profile: Path) -> str:
    args = [
        chromium(),
        *FLAGS,
        f"--user-data-dir={profile}",
        "--virtual-time-budget=15000",
        "--dump-dom",
        path.as_uri(),
    ]
    run = subprocess.run(args, capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, f"chromium failed ({run.returncode}): {run.stderr[-2000:]}"
    return run.stdout


def play_once(replay: str) -> str:
    """The replay page with its animation played once: a looping page keeps headless Chromium rendering."""
    import base64
    import json

    from gddpg.viz import wire

    m = re.search(r'(<script id="gddpg-commands" type="application/json">)(.*?)(</script>)', replay, re.S)
    commands = [wire.unpack(base64.b64decode(c)) for c in json.loads(m.group(2))]
    for c in commands:
        if c.get("type") == "set_animation":
            c["options"]["repetitions"] = 1
    encoded = json.dumps([base64.b64encode(wire.pack(c)).decode("ascii") for c in commands])
    return replay[: m.start(2)] + encoded + replay[m.end(2) :]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    assert local_mathjax() is not None, (
        "no local MathJax: run `bash tests/ensure_mathjax.sh` (make test does; it needs root and apt-get) "
        "or set GDDPG_MATHJAX"
    )
    mp = pytest.MonkeyPatch()
    mp.setenv("FAST", "1")
    mp.setenv("GDDPG_SOLUTIONS", "1")
    out = tmp_path_factory.mktemp("export")
    pages = {}
    try:
        for prefix in ("00", "03", "06"):
            (path,) = NOTEBOOKS.glob(f"{prefix}_*.ipynb")
            pages[prefix] = export_html(execute(path), out / f"{path.stem}.html")
    finally:
        mp.undo()
    return pages


@pytest.mark.parametrize("prefix", ["00", "03", "06"])
def test_exported_equations_are_typeset_offline(exported, prefix, tmp_path):
    page = exported[prefix]
    source = page.read_text()
    assert not re.findall(r'<script[^>]* src="https?://', source), (
        "every script comes from this machine, none from a CDN"
    )
    assert 'src="file://' in source and "MathJax.js" in source
    text = _Text()
    text.feed(rendered_dom(page, tmp_path / "profile"))
    (path,) = NOTEBOOKS.glob(f"{prefix}_*.ipynb")
    cells = json.loads(path.read_text())["cells"]
    maths = sum(len(RAW_MATH.findall("".join(c["source"]))) for c in cells if c["cell_type"] == "markdown")
    assert text.mathjax >= min(maths, 1), (
        f"MathJax typeset {text.mathjax} elements for {maths} equations in the markdown"
    )
    raw = RAW_MATH.findall(" ".join(text.parts))
    assert not raw, f"raw LaTeX left in the page: {raw[:5]}"


@pytest.mark.parametrize("prefix", ["00"])  # 03 and 06 embed the same replay page (one screenshot keeps the test short)
def test_exported_replay_draws_the_brick(exported, prefix, tmp_path):
    frames = [html.unescape(m) for m in re.findall(r'srcdoc="([^"]*)"', exported[prefix].read_text())]
    replays = [f for f in frames if "meshcat" in f.lower()]
    assert replays, "the export embeds a self-contained replay"
    page = tmp_path / "replay.html"
    page.write_text(play_once(replays[-1]), encoding="utf-8")
    assert_scene_shown(screenshot(page.as_uri(), tmp_path / "replay.png", tmp_path / "profile-replay"))
