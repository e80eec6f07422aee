"""Sphinx configuration of the gddpg site; ``make docs`` (docs/build.py) stages and builds it offline."""

import os
import sys
import types

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))  # build.py also sets PYTHONPATH
# autosummary imports every submodule; gddpg.__main__ would run the CLI on import: stand in an empty module
sys.modules.setdefault("gddpg.__main__", types.ModuleType("gddpg.__main__"))

project = "gddpg"
author = "gddpg developers"
copyright = "the gddpg developers; the method is Fan, Luo and Tomizuka, ICRA 2019"
extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]

# Markdown (MyST): $...$ math in pages and notebooks, ::: fences, heading anchors for links such as page.md#section
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
# The notebooks are executed by docs/build.py (FAST=1 GDDPG_SOLUTIONS=1, two kernels side by side), not here
nb_execution_mode = "off"
nb_merge_streams = True

# MathJax 2 from the site itself (copied by docs/build.py from the pinned jupyter-server-mathjax): no CDN
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full"
# myst-nb marks its pages tex2jax_ignore (its own parser already found the math): process the math elements by class
mathjax2_config = {
    "tex2jax": {
        "inlineMath": [["\\(", "\\)"]],
        "displayMath": [["\\[", "\\]"]],
        "processEscapes": True,
        "processClass": "math|tex2jax_process|mathjax_process|output_area",
    }
}

autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = False

templates_path = ["_templates"]
html_theme = "furo"
html_title = "gddpg: guided-DDPG for high-precision assembly"
html_static_path = ["_static"]
html_extra_path = ["_extra"]  # the meshcat replays, served as they are (self-contained HTML)
html_css_files = ["gddpg.css"]
html_show_sourcelink = False
exclude_patterns = ["_build", "_extra", "shipped", "**/_*.md", "**/_notebooks.txt", "**.ipynb_checkpoints"]
suppress_warnings = ["myst.header", "mystnb.unknown_mime_type", "autosummary.import_cycle", "ref.python"]


def _plain_bars(app, what, name, obj, options, lines):
    """Docstrings write |x| for a norm or a set's size; reST would read it as a substitution: escape the bars."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _plain_bars)
