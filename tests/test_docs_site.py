"""The documentation site, built offline and opened in a real headless Chromium (``make docs-test``).

Builds every page of the site with one notebook executed (``docs/build.py --notebooks``; ``make docs`` executes
them all), then checks what a reader sees: the home page, a notebook page whose equations MathJax typeset and
whose figure is there, a results page whose embedded meshcat replay draws the scene, and search returning a hit;
and that no page loads anything from the network. Fails (never skips) when chromium is missing:
``tests/ensure_chromium.sh`` installs it.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import sphinx  # noqa: E402,F401  (the site's generator: environment.txt pins it; missing, the test fails, never skips)

pytest.importorskip("meshcat")
from test_viz_browser import FLAGS, brick_pixels, chromium  # noqa: E402  (the same Chromium lookup and brick-red test)

pytestmark = [pytest.mark.docs, pytest.mark.browser, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
BUILD_TIMEOUT_S = 1800
# a resource the browser would fetch from the network (a plain link to another site is not one)
REMOTE = re.compile(
    r"""<(?:script|img|iframe|source|embed|audio|video)\b[^>]*\bsrc\s*=\s*["']?(?:https?:)?//|<link\b[^>]*\bhref\s*=\s*["']?(?:https?:)?//|url\(\s*["']?https?://|@import\s+["']https?://""",
    re.IGNORECASE,
)


def course_notebook() -> Path:
    """The notebook the test builds: ``$GDDPG_DOCS_NOTEBOOK``, else the first with equations in its prose and a plot."""
    if os.environ.get("GDDPG_DOCS_NOTEBOOK"):
        return ROOT / "notebooks" / os.environ["GDDPG_DOCS_NOTEBOOK"]
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        prose = "".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
        code = "".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        if re.search(r"\$[^$\n]+\$", prose) and ("plt." in code or "plot" in code):
            return path
    pytest.fail("no notebook in notebooks/ has both equations and a plot")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The built site; ``$GDDPG_DOCS_SITE`` names an already built one to check instead (while editing the tests)."""
    if os.environ.get("GDDPG_DOCS_SITE"):
        return Path(os.environ["GDDPG_DOCS_SITE"])
    out = tmp_path_factory.mktemp("docs") / "site"
    cmd = [sys.executable, str(ROOT / "docs" / "build.py"), "--notebooks", course_notebook().name, "--out", str(out)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S, cwd=ROOT)
    assert run.returncode == 0, f"docs/build.py failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    return out


def dom(page: Path, profile: Path, budget_ms: int = 15000, query: str = "") -> str:
    """The page's DOM after ``budget_ms`` of virtual time in headless Chromium (its scripts run)."""
    args = [
        chromium(),
        *FLAGS,
        f"--user-data-dir={profile}",
        f"--virtual-time-budget={budget_ms}",
        "--dump-dom",
        page.as_uri() + query,
    ]
    run = subprocess.run(args, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, f"chromium failed ({run.returncode}): {run.stderr[-2000:]}"
    return run.stdout


def screenshot(url: str, out: Path, profile: Path, size: tuple[int, int]) -> np.ndarray:
    from PIL import Image

    args = [
        chromium(),
        *FLAGS,
        f"--user-data-dir={profile}",
        f"--screenshot={out}",
        f"--window-size={size[0]},{size[1]}",
        "--virtual-time-budget=8000",
        url,
    ]
    run = subprocess.run(args, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0 and out.exists(), f"chromium failed ({run.returncode}): {run.stderr[-2000:]}"
    return np.asarray(Image.open(out).convert("RGB"), dtype=np.int32)


class _Visible(HTMLParser):
    """The visible text of a page (outside script, style, pre, code), and its <img> sources."""

    SKIP = {"script", "style", "pre", "code", "textarea", "svg"}

    def __init__(self):
        super().__init__()
        self.depth, self.text, self.images = 0, [], []

    def handle_starttag(self, tag, attrs):
        if tag in self.SKIP:
            self.depth += 1
        if tag == "img":
            self.images.append(dict(attrs).get("src", ""))

    def handle_endtag(self, tag):
        if tag in self.SKIP and self.depth:
            self.depth -= 1

    def handle_data(self, data):
        if not self.depth:
            self.text.append(data)


def visible(html: str) -> _Visible:
    parser = _Visible()
    parser.feed(html)
    return parser


def test_home_page(site, tmp_path):
    html = dom(site / "index.html", tmp_path / "profile")
    text = " ".join(visible(html).text)
    assert "guided-DDPG" in text and "jupyter lab notebooks/" in html
    for page in (
        "course/index.html",
        "results/index.html",
        "settings/index.html",
        "reference/cli.html",
        "reference/api.html",
        "physics.html",
    ):
        assert f'href="{page}' in html, f"the home page does not link {page}"
    assert 'src="replays/guided-ddpg-seating.html"' in html


def test_notebook_page_typesets_math_and_shows_its_figure(site, tmp_path):
    name = course_notebook().stem
    page = site / "course" / f"{name}.html"
    html = dom(page, tmp_path / "profile", budget_ms=20000)
    source = page.read_text(encoding="utf-8")
    equations = source.count('class="math notranslate nohighlight"')
    assert equations > 0, f"{name}: no equation reached the page"
    typeset = html.count('class="MathJax"') + html.count('class="MathJax_Display"') + html.count('class="MathJax_SVG"')
    assert typeset >= equations, f"{name}: MathJax typeset {typeset} of {equations} equations"
    seen = visible(html)
    assert not re.search(r"\\\(|\\\[", " ".join(seen.text)), f"{name}: raw LaTeX left in the text"
    figures = [src for src in seen.images if "_images/" in src]
    assert figures, f"{name}: no figure on the page"
    assert (page.parent / figures[0]).resolve().stat().st_size > 5000, f"{figures[0]} is not a drawn figure"
    assert "Executed in fast mode" in " ".join(seen.text), "the page is not stamped as executed in fast mode"


def test_results_page_replay_draws_the_scene(site, tmp_path):
    page = site / "results" / "adaptability.html"
    assert 'src="../replays/robust-4mm.html"' in page.read_text(encoding="utf-8")
    # the page opens on the replay (right under its title): the first screen holds its canvas and no figure
    img = screenshot(page.as_uri(), tmp_path / "shot.png", tmp_path / "profile", (1200, 900))
    red = brick_pixels(img)
    colours = len(np.unique((img // 16).reshape(-1, 3), axis=0))
    assert red > 1000, f"only {red} brick-red pixels where the replay should be: the scene did not draw"
    assert colours > 20, f"only {colours} colour bins: a blank canvas"


def test_search_returns_a_hit(site, tmp_path):
    # Sphinx's search page reads its index from searchindex.js (a script tag), so it works from file:// too
    html = dom(Path(site / "search.html"), tmp_path / "profile", budget_ms=20000, query="?q=protective+stop")
    listing = html.split('id="search-results"', 1)[-1]
    hits = re.findall(r'<a href="([^"]+)"', listing)
    assert hits, "search for 'protective stop' returned no hit"
    assert any("physics" in h for h in hits), f"the physics page is not among the hits: {hits[:10]}"


def test_no_page_loads_from_the_network(site):
    offenders = {}
    for page in site.rglob("*.html"):
        if "_static" in page.parts:
            continue
        found = [m.group(0) for m in REMOTE.finditer(page.read_text(encoding="utf-8", errors="replace"))]
        if found:
            offenders[str(page.relative_to(site))] = found[:3]
    assert offenders == {}, f"pages that would fetch from the network: {offenders}"


def test_reference_pages_cover_the_code(site):
    from gddpg import benchmarks, cli

    text = (site / "reference" / "cli.html").read_text(encoding="utf-8")
    for name in [*cli.COMMANDS, *(f"bench {b}" for b in benchmarks.BENCHMARKS)]:
        assert f"gddpg {name}" in text, f"the CLI reference lacks `gddpg {name}`"
    assert "--supervisor-action-bound" in text, "the train command's flags are not in the CLI reference"
    api = "".join(p.read_text(encoding="utf-8") for p in (site / "reference" / "generated").glob("gddpg.guided*.html"))
    assert "GuidedDDPGConfig" in api and "critic_supervision_loss" in api, (
        "the API reference lacks guided-DDPG's config and losses"
    )


@pytest.mark.parametrize("name", ["table1", "fig5", "fig6", "adaptability", "supervisor"])
def test_results_page_has_its_figure_the_papers_number_and_the_command(site, name):
    page = site / "results" / f"{name}.html"
    html = page.read_text(encoding="utf-8")
    images = [src for src in visible(html).images if "_images/" in src]
    assert images, f"results/{name}: no figure"
    for src in images:
        assert (page.parent / src).resolve().is_file(), f"results/{name}: figure {src} is missing from the site"
    assert "paper" in html.lower(), f"results/{name}: the paper's number is not beside ours"
    assert "python -m gddpg" in re.sub(r"<[^>]+>", "", html), f"results/{name}: no command regenerates its figure"
