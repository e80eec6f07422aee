"""Export a notebook to HTML that reads offline: equations typeset by a MathJax from this machine, not a CDN.

nbconvert's HTML template loads MathJax 2 from cdnjs by default
(``HTMLExporter.mathjax_url``); with no network the LaTeX stays raw. This
module points it at a local copy, and leaves out the two other CDN scripts
of the template (require.js and the widget manager, which these notebooks do
not need): ``$GDDPG_MATHJAX`` (a path to MathJax.js),
else Debian's ``libjs-mathjax`` (``/usr/share/javascript/mathjax/MathJax.js``,
``apt-get install libjs-mathjax``). The page then loads MathJax through a
``file://`` URL, so it renders offline on the machine that exported it (or any
machine with the same package); the replays and snapshots are self-contained
iframes and need nothing.
"""

from __future__ import annotations

import copy
import os
import re
from pathlib import Path

MATHJAX_CANDIDATES = (
    "/usr/share/javascript/mathjax/MathJax.js",
    "/usr/share/mathjax/MathJax.js",
    "/usr/share/nodejs/mathjax/MathJax.js",
)


def local_mathjax() -> Path | None:
    """The local MathJax.js (``$GDDPG_MATHJAX`` first), or None when there is none."""
    for candidate in (os.environ.get("GDDPG_MATHJAX"), *MATHJAX_CANDIDATES):
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    return None


def execute(notebook: str | Path, timeout: int = 600):
    """Run ``notebook`` in a fresh kernel, from its own folder (as nbmake does); returns the executed notebook node."""
    import nbformat
    from nbclient import NotebookClient

    notebook = Path(notebook)
    nb = nbformat.read(notebook, as_version=4)
    NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(notebook.parent)}}
    ).execute()
    return nb


def export_html(nb, out: str | Path, mathjax: Path | None = None) -> Path:
    """Write ``nb`` (a notebook node or path) as HTML to ``out`` with MathJax from this machine.

    Raises RuntimeError naming the fix when no local MathJax is found (the page would otherwise need the CDN).
    """
    import nbformat
    from nbconvert import HTMLExporter

    mathjax = mathjax or local_mathjax()
    if mathjax is None:
        raise RuntimeError(
            "no local MathJax found: apt-get install libjs-mathjax, or set GDDPG_MATHJAX to a MathJax 2 MathJax.js"
        )
    if not isinstance(nb, nbformat.NotebookNode):
        nb = nbformat.read(str(nb), as_version=4)
    nb = copy.deepcopy(nb)
    # the widget manager would come from unpkg: leave it out, widget outputs fall back to their text (the
    # notebooks print a static form of their controls beside them)
    nb.metadata.pop("widgets", None)
    exporter = HTMLExporter(mathjax_url=f"{Path(mathjax).resolve().as_uri()}?config=TeX-AMS_HTML-full")
    body, _ = exporter.from_notebook_node(nb)
    # require.js (from cdnjs) serves only the widget manager and legacy outputs: none here
    body = re.sub(r'<script src="https://[^"]*require[^"]*"></script>', "", body)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(body, encoding="utf-8")
    return out
