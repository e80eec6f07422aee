"""Showing a view in Jupyter: an iframe to the live server, or a self-contained page.

An iframe to ``http://127.0.0.1:PORT`` only works when the browser runs on
the kernel's machine. When the kernel is remote (JupyterHub, Colab, a
container behind a proxy), or when the notebook must still show the scene
after the kernel is gone (nbconvert, GitHub), the static page is embedded
instead via ``srcdoc``. ``GDDPG_VIZ_STATIC=1`` forces the static form;
``GDDPG_VIZ_STATIC=0`` forces the iframe.
"""

from __future__ import annotations

import html as _html
import os

VIEW_MODES = ("auto", "iframe", "static")
_REMOTE_HINTS = ("JUPYTERHUB_API_URL", "COLAB_RELEASE_TAG", "CODESPACES", "BINDER_SERVICE_HOST")


def prefer_static() -> bool:
    """Whether ``mode="auto"`` should embed the static page rather than an iframe to the server."""
    forced = os.environ.get("GDDPG_VIZ_STATIC")
    if forced is not None and forced.strip() != "":
        return forced.strip().lower() not in ("0", "false", "no")
    return any(os.environ.get(k) for k in _REMOTE_HINTS)


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`VIEW_MODES`, else ValueError naming them."""
    if mode not in VIEW_MODES:
        raise ValueError(f"mode must be one of {', '.join(VIEW_MODES)}; got {mode!r}")
    return mode


def _check_height(height: int) -> int:
    if not isinstance(height, int) or isinstance(height, bool) or not 100 <= height <= 4000:
        raise ValueError(f"height must be an integer in [100, 4000] pixels; got {height!r}")
    return height


def iframe_markup(url: str, height: int = 420) -> str:
    """HTML of a resizable iframe showing ``url``.

    Args:
        url: the live viewer's address.
        height: iframe height in pixels, in [100, 4000].
    """
    height = _check_height(height)
    return (
        f'<div style="height:{height}px;width:100%;overflow:hidden;resize:both"><iframe '
        f'src="{_html.escape(url, quote=True)}" style="width:100%;height:100%;border:none"></iframe></div>'
    )


def srcdoc_markup(page: str, height: int = 420) -> str:
    """HTML of an iframe embedding the whole ``page`` (works with no kernel and offline).

    Args:
        page: a complete HTML document (e.g. a replay).
        height: iframe height in pixels, in [100, 4000].
    """
    height = _check_height(height)
    return (
        f'<div style="height:{height}px;width:100%;overflow:hidden;resize:both"><iframe '
        f'srcdoc="{_html.escape(page, quote=True)}" style="width:100%;height:100%;border:none"></iframe></div>'
    )


def side_by_side(pages: list[tuple[str, str]], height: int = 360):
    """Self-contained pages (e.g. replays' ``to_html()``) in a row of iframes, each under its caption, as an
    ``IPython.display.HTML``.

    Args:
        pages: (caption, complete HTML document) pairs, left to right.
        height: each iframe's height in pixels, in [100, 4000].
    """
    cells = "".join(
        '<div style="flex:1;min-width:260px"><div style="font:13px sans-serif;margin:2px 0">'
        f"{_html.escape(caption)}</div>{srcdoc_markup(page, height)}</div>"
        for caption, page in pages
    )
    return display_html(f'<div style="display:flex;gap:8px;flex-wrap:wrap">{cells}</div>')


def display_html(markup: str):
    """An ``IPython.display.HTML`` of ``markup`` (the notebook renders it when it is a cell's last value)."""
    try:
        from IPython.display import HTML
    except ImportError as exc:  # pragma: no cover - notebooks always have IPython
        raise ImportError("showing a view inline needs IPython (pip install 'gddpg[notebooks]')") from exc
    return HTML(markup)
