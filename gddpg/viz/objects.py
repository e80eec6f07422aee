"""three.js objects (via meshcat.geometry) for geoms and overlays, and the scene's setup commands.

Everything here runs once per scene; per-frame updates are transforms only.
meshcat is imported inside the functions, so ``import gddpg.viz`` works
without it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gddpg.viz import wire
from gddpg.viz.overlays import (
    CONTACT_PATH,
    FORCE_HEAD,
    FORCE_PATH,
    FORCE_SHAFT,
    HOLE_NOMINAL,
    HOLE_TRUE,
    OverlayOptions,
)
from gddpg.viz.scene import ROOT, Y_TO_Z, GeomSpec, SceneModel


def _geometry():
    try:
        import meshcat.geometry as mg
    except ImportError as exc:
        raise ImportError("gddpg.viz needs meshcat to draw (pip install 'gddpg[viz]' or meshcat>=0.3.2)") from exc
    return mg


def rgb_hex(rgb: np.ndarray) -> int:
    """0xRRGGBB of ``rgb``, an RGB(A) sequence in [0, 1] (alpha ignored)."""
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _object_json(geometry: Any, material: Any, intrinsic: np.ndarray, kind: str = "Mesh") -> dict[str, Any]:
    mg = _geometry()
    cls = {"Mesh": mg.Mesh, "LineSegments": mg.LineSegments, "Points": mg.Points}[kind]
    obj = cls(geometry, material).lower()
    obj["object"]["matrix"] = wire.column_major(intrinsic)  # meshcat writes it row-major
    return obj


def _plane_geometry(width: float, height: float):
    mg = _geometry()

    class PlaneGeometry(mg.Geometry):  # three.js's, in the xy plane facing +z, like MuJoCo's plane
        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": width, "height": height}

    return PlaneGeometry()


def geom_object(spec: GeomSpec) -> dict[str, Any]:
    """The three.js object JSON of one mirrored geom (shape, colour, intrinsic matrix).

    Args:
        spec: the geom, from :class:`gddpg.viz.scene.SceneModel`.
    """
    mg = _geometry()
    s = spec.size
    extra: dict[str, Any] = {}
    if spec.kind == "box":
        geometry = mg.Box(2 * s[:3])
    elif spec.kind == "sphere":
        geometry = mg.Sphere(s[0])
    elif spec.kind == "ellipsoid":
        geometry = mg.Sphere(1.0)  # scaled by the intrinsic matrix
    elif spec.kind == "cylinder":
        geometry = mg.Cylinder(2 * s[1], s[0])
    elif spec.kind == "plane":
        geometry = _plane_geometry(2 * s[0], 2 * s[1])
    elif spec.kind in ("mesh", "capsule"):
        geometry = mg.TriangularMeshGeometry(spec.vertices, spec.faces)
        extra = {"flatShading": spec.kind == "mesh"}
    else:  # pragma: no cover - SceneModel filters kinds
        raise ValueError(
            f"geom kind must be one of box, sphere, ellipsoid, cylinder, plane, mesh, capsule; got {spec.kind!r}"
        )
    alpha = float(spec.rgba[3])
    material = mg.MeshPhongMaterial(color=rgb_hex(spec.rgba), opacity=alpha, transparent=alpha < 1.0, **extra)
    return _object_json(geometry, material, spec.intrinsic)


def _triad_json(scale: float, colors: np.ndarray) -> dict[str, Any]:
    mg = _geometry()
    pts = np.array([[0, 0, 0], [scale, 0, 0], [0, 0, 0], [0, scale, 0], [0, 0, 0], [0, 0, scale]], dtype=np.float32).T
    geometry = mg.PointsGeometry(position=pts, color=np.asarray(colors, dtype=np.float32).T)
    return _object_json(
        geometry, _on_top(mg.LineBasicMaterial, 0xFFFFFF, vertexColors=True, linewidth=2.0), np.eye(4), "LineSegments"
    )


def _on_top(cls, color: int, **kwargs):
    """A material drawn over the scene: contacts sit inside the hole, the arrow inside the tool."""
    # Transparent materials render after opaque ones; without depth test nothing hides them.
    return cls(color=color, transparent=True, opacity=1.0, depthTest=False, depthWrite=False, **kwargs)


def overlay_objects(opts: OverlayOptions) -> list[dict[str, Any]]:
    """set_object/set_property commands that create the overlay nodes (all hidden until used).

    Args:
        opts: which overlays, and their sizes.
    """
    mg = _geometry()
    cmds: list[dict[str, Any]] = []
    if opts.force_arrow:
        r = opts.arrow_radius
        shaft = mg.Cylinder(1.0, r)  # unit length along y, scaled per frame
        head = mg.Cylinder(opts.arrow_head, radiusTop=0.0, radiusBottom=2.5 * r)
        shift = np.eye(4)
        shift[1, 3] = 0.5
        head_shift = np.eye(4)
        head_shift[1, 3] = opts.arrow_head / 2
        color = rgb_hex(opts.force_rgb)
        cmds.append(wire.set_object(FORCE_SHAFT, _object_json(shaft, _on_top(mg.MeshPhongMaterial, color), shift)))
        cmds.append(wire.set_object(FORCE_HEAD, _object_json(head, _on_top(mg.MeshPhongMaterial, color), head_shift)))
        cmds.append(wire.set_property(FORCE_PATH, "visible", False))
    if opts.contacts:
        material = _on_top(mg.MeshPhongMaterial, rgb_hex(opts.contact_rgb))
        for i in range(opts.max_contacts):
            path = f"{CONTACT_PATH}/c{i}"
            cmds.append(wire.set_object(path, _object_json(mg.Sphere(opts.contact_radius), material, np.eye(4))))
            cmds.append(wire.set_property(path, "visible", False))
    if opts.hole_frames:
        true_colors = np.array([[1, 0, 0], [1, 0.6, 0], [0, 1, 0], [0.6, 1, 0], [0, 0, 1], [0, 0.6, 1]])
        grey = np.full((6, 3), 0.85)
        cmds.append(wire.set_object(HOLE_TRUE, _triad_json(opts.frame_size, true_colors)))
        cmds.append(wire.set_object(HOLE_NOMINAL, _triad_json(0.8 * opts.frame_size, grey)))
        cmds.append(wire.set_property(HOLE_TRUE, "visible", False))
        cmds.append(wire.set_property(HOLE_NOMINAL, "visible", False))
    return cmds


def scene_commands(scene: SceneModel, body_matrices: np.ndarray, opts: OverlayOptions) -> list[dict[str, Any]]:
    """Every command that builds the scene: geoms, their poses in the bodies, body poses, overlays.

    Args:
        scene: the mirrored model.
        body_matrices: (nbody, 4, 4) world poses of every body, e.g.
            ``scene.body_matrices(data, np.arange(model.nbody))``.
        opts: overlay options.
    """
    cmds = [wire.delete(ROOT)]  # a fresh tree when a server is re-used
    for spec in scene.geoms:
        cmds.append(wire.set_object(spec.path, geom_object(spec)))
        cmds.append(wire.set_transform(spec.path, spec.local))
    for path, mat in zip(scene.body_paths, body_matrices, strict=True):
        cmds.append(wire.set_transform(path, mat))
    cmds += overlay_objects(opts)
    return cmds


def text_panel(text: str, width: float, height: float) -> dict[str, Any]:
    """A flat panel with ``text`` drawn on it (meshcat's ``_text`` texture), facing -y.

    Args:
        text: one line of text.
        width: panel width (m).
        height: panel height (m).
    """
    mg = _geometry()
    texture = mg.GenericTexture({"type": "_text", "text": text, "font_size": 40, "font_face": "sans-serif"})
    material = mg.MeshBasicMaterial(
        color=0xFFFFFF, map=texture, transparent=True, opacity=1.0, depthTest=False, depthWrite=False
    )
    return _object_json(_plane_geometry(width, height), material, Y_TO_Z)
