"""meshcat's wire format: msgpack-encoded commands, with a fast path for transforms.

A command is a dict such as ``{"type": "set_transform", "path": ..., "matrix":
[16 floats, column-major]}``; the server forwards the msgpack bytes unchanged
to browsers, and the static HTML embeds the same bytes. Body poses are sent
every frame, so :class:`TransformPacker` writes their msgpack bytes with
numpy instead of a generic (pure-Python) encoder.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _umsgpack():
    try:
        import umsgpack  # ships with meshcat
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("gddpg.viz needs meshcat (pip install 'gddpg[viz]' or meshcat>=0.3.2)") from exc
    return umsgpack


def pack(command: dict[str, Any]) -> bytes:
    """msgpack bytes of one meshcat command dict (any type)."""
    return _umsgpack().packb(command)


def unpack(data: bytes) -> dict[str, Any]:
    """The command dict of msgpack ``data`` (tests and HTML inspection)."""
    return _umsgpack().unpackb(data)


def column_major(matrix: np.ndarray) -> list[float]:
    """meshcat/three.js order of a 4x4 matrix (column-major), as floats."""
    return [float(x) for x in np.asarray(matrix, dtype=float).T.ravel()]


def set_transform(path: str, matrix: np.ndarray) -> dict[str, Any]:
    """Set the 4x4 ``matrix`` (row-major numpy) of the node at ``path``."""
    return {"type": "set_transform", "path": path, "matrix": column_major(matrix)}


def set_property(path: str, key: str, value: Any) -> dict[str, Any]:
    """Set attribute ``key`` (e.g. "visible", "position") of the three.js object at ``path`` to ``value``."""
    return {"type": "set_property", "path": path, "property": key, "value": value}


def set_object(path: str, object_json: dict[str, Any]) -> dict[str, Any]:
    """Put the three.js object ``object_json`` (an ``Object.lower()``) at ``path``."""
    return {"type": "set_object", "path": path, "object": object_json}


def delete(path: str) -> dict[str, Any]:
    """Remove the node at ``path`` and everything under it."""
    return {"type": "delete", "path": path}


_F8 = np.dtype([("tag", "u1"), ("value", ">f8")])  # msgpack float64: 0xcb + 8 big-endian bytes


class TransformPacker:
    """msgpack bytes of ``set_transform`` for a fixed list of paths, built with numpy.

    Args:
        paths: meshcat paths, one per matrix row passed to :meth:`pack`.
    """

    def __init__(self, paths: list[str]):
        mp = _umsgpack()
        head = b"\x83" + mp.packb("type") + mp.packb("set_transform") + mp.packb("path")
        tail = mp.packb("matrix") + b"\xdc\x00\x10"  # array16 of 16 entries
        self.paths = list(paths)
        self.path_bytes = [p.encode("utf-8") for p in self.paths]
        self.prefixes = [head + mp.packb(p) + tail for p in self.paths]

    def pack(self, matrices: np.ndarray, rows: np.ndarray | None = None) -> list[bytes]:
        """Encoded commands for ``matrices`` (n, 4, 4), one per path (or per index in ``rows``).

        Args:
            matrices: world transforms, one per path in ``rows`` order.
            rows: indices into :attr:`paths` of the matrices; None for all paths in order.
        """
        n = matrices.shape[0]
        rows = np.arange(n) if rows is None else rows
        buf = np.empty((n, 16), dtype=_F8)
        buf["tag"] = 0xCB
        buf["value"] = matrices.transpose(0, 2, 1).reshape(n, 16)
        raw = buf.tobytes()
        step = 16 * _F8.itemsize
        return [self.prefixes[r] + raw[i * step : (i + 1) * step] for i, r in enumerate(rows)]
