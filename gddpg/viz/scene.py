"""Mirror a MuJoCo model as a meshcat scene description (no meshcat import here).

Layout of the meshcat tree (under ``ROOT``)::

    ROOT/bodies/<body>               one node per body: its world pose, sent each frame
    ROOT/bodies/<body>/<geom>        the geom's pose in its body (sent once)
    ROOT/bodies/<body>/<geom>/<object>  the primitive, with a fixed "intrinsic" matrix

The intrinsic matrix adapts three.js primitives to MuJoCo's conventions:
three.js cylinders have their axis along y (MuJoCo: z), and ellipsoids are a
unit sphere scaled by the radii. So a geom node's world transform equals
MuJoCo's ``geom_xpos``/``geom_xmat`` exactly, and the drawn shape is that
frame times the intrinsic matrix.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import mujoco
import numpy as np

ROOT = "/meshcat/gddpg"
GEOM_KINDS = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
DEFAULT_GROUPS = (0, 1, 2)  # what MuJoCo's own viewer shows by default
INFINITE_PLANE_HALF = 1.0  # a MuJoCo plane of size 0 is infinite; draw 2 m x 2 m
_MUJOCO_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)
# three.js cylinder axis (y) -> MuJoCo axis (z): a rotation of +90 deg about x.
Y_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class GeomSpec:
    """One mirrored geom: everything needed to draw it, in its body's frame."""

    geom_id: int
    body_id: int
    kind: str  # a value of GEOM_KINDS
    size: np.ndarray  # MuJoCo geom_size (3,)
    rgba: np.ndarray  # (4,) in [0, 1]
    local: np.ndarray  # (4, 4) pose of the geom in its body frame
    intrinsic: np.ndarray  # (4, 4) primitive -> geom frame (axis swap, scaling)
    path: str  # meshcat path of the geom node
    vertices: np.ndarray | None = field(default=None, repr=False)  # (V, 3) for mesh and capsule
    faces: np.ndarray | None = field(default=None, repr=False)  # (F, 3)


def node_name(prefix: str, index: int, name: str | None) -> str:
    """A meshcat-safe, unique node name ``<prefix><index>_<name>`` (meshcat splits paths on '/').

    Args:
        prefix: "b" for bodies, "g" for geoms.
        index: the MuJoCo id (keeps names unique when MuJoCo names repeat or are empty).
        name: the MuJoCo name, or None.
    """
    clean = re.sub(r"[^A-Za-z0-9_.-]", "_", name or "")
    return f"{prefix}{index}_{clean}" if clean else f"{prefix}{index}"


def pose_matrix(pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """A 4x4 homogeneous transform from a position (3,) and a rotation matrix (3, 3) or (9,)."""
    out = np.eye(4)
    out[:3, :3] = np.asarray(rot, dtype=float).reshape(3, 3)
    out[:3, 3] = pos
    return out


def quat_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of ``quat_wxyz``, a MuJoCo quaternion (w, x, y, z)."""
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat_wxyz, dtype=float))
    return out.reshape(3, 3)


def capsule_mesh(
    radius: float, half_length: float, segments: int = 24, rings: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a capsule along z (MuJoCo's axis): two hemispheres joined by a tube.

    Args:
        radius: capsule radius (m), > 0.
        half_length: half the length of the cylindrical part (m), >= 0.
        segments: vertices around the axis, >= 3.
        rings: latitude rings per hemisphere, >= 1.
    """
    if radius <= 0 or half_length < 0:
        raise ValueError(f"capsule needs radius > 0 and half_length >= 0; got {radius!r}, {half_length!r}")
    # Latitudes from the bottom pole to the top pole; the equator ring appears once per hemisphere.
    lat = np.concatenate([np.linspace(-np.pi / 2, 0.0, rings + 1), np.linspace(0.0, np.pi / 2, rings + 1)])
    zoff = np.concatenate([np.full(rings + 1, -half_length), np.full(rings + 1, half_length)])
    lon = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring_r = radius * np.cos(lat)
    ring_z = radius * np.sin(lat) + zoff
    verts = np.stack(
        [
            (ring_r[:, None] * np.cos(lon)[None, :]).ravel(),
            (ring_r[:, None] * np.sin(lon)[None, :]).ravel(),
            np.repeat(ring_z, segments),
        ],
        axis=1,
    )
    faces = []
    for i in range(len(lat) - 1):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            faces += [(a, b, d), (a, d, c)]  # counter-clockwise seen from outside
    return verts, np.asarray(faces, dtype=np.int64)


def _geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    rgba = np.array(model.geom_rgba[g], dtype=np.float32)
    mat = int(model.geom_matid[g])
    # MuJoCo: a geom's rgba overrides its material's only when changed from the default.
    if mat >= 0 and np.allclose(rgba, _MUJOCO_DEFAULT_RGBA):
        rgba = np.array(model.mat_rgba[mat], dtype=np.float32)
    return rgba


def _intrinsic(kind: str, size: np.ndarray) -> np.ndarray:
    if kind == "cylinder":
        return Y_TO_Z.copy()
    if kind == "ellipsoid":
        return np.diag([size[0], size[1], size[2], 1.0])
    return np.eye(4)


class SceneModel:
    """The part of a MuJoCo model that meshcat draws, and how bodies move.

    Args:
        model: the compiled MuJoCo model.
        groups: geom groups to mirror (MuJoCo's viewer shows 0, 1, 2 by default);
            each an integer in [0, 5].
        skip_transparent: leave out geoms whose alpha is 0 (invisible in MuJoCo).
    """

    def __init__(self, model: mujoco.MjModel, groups: tuple[int, ...] = DEFAULT_GROUPS, skip_transparent: bool = True):
        if not isinstance(model, mujoco.MjModel):
            raise ValueError(f"model must be a mujoco.MjModel; got {type(model).__name__}")
        groups = tuple(groups)
        if not groups or any(not isinstance(x, (int, np.integer)) or not 0 <= x <= 5 for x in groups):
            raise ValueError(f"groups must be a non-empty tuple of integers in [0, 5]; got {groups!r}")
        self.model = model
        self.body_paths = [
            f"{ROOT}/bodies/{node_name('b', b, mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b))}"
            for b in range(model.nbody)
        ]
        # A body moves if it or an ancestor has a joint or is a mocap body.
        moving = np.zeros(model.nbody, dtype=bool)
        for b in range(1, model.nbody):  # parents come before children in MuJoCo
            moving[b] = model.body_dofnum[b] > 0 or model.body_mocapid[b] >= 0 or moving[model.body_parentid[b]]
        self.moving = moving
        self.moving_ids = np.flatnonzero(moving)
        self.static_ids = np.flatnonzero(~moving)
        self.geoms: list[GeomSpec] = []
        self.skipped: list[int] = []  # geoms of kinds meshcat cannot draw (hfield, sdf)
        for g in range(model.ngeom):
            if int(model.geom_group[g]) not in groups:
                continue
            rgba = _geom_rgba(model, g)
            if skip_transparent and rgba[3] <= 0.0:
                continue
            kind = GEOM_KINDS.get(int(model.geom_type[g]))
            if kind is None:
                self.skipped.append(g)
                continue
            self.geoms.append(self._spec(g, kind, rgba))

    def _spec(self, g: int, kind: str, rgba: np.ndarray) -> GeomSpec:
        m = self.model
        body = int(m.geom_bodyid[g])
        size = np.array(m.geom_size[g], dtype=float)
        local = pose_matrix(m.geom_pos[g], quat_matrix(m.geom_quat[g]))
        path = f"{self.body_paths[body]}/{node_name('g', g, mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g))}"
        verts = faces = None
        if kind == "mesh":
            mesh = int(m.geom_dataid[g])
            v0, nv = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
            f0, nf = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
            verts = np.array(m.mesh_vert[v0 : v0 + nv], dtype=float)
            faces = np.array(m.mesh_face[f0 : f0 + nf], dtype=np.int64)
        elif kind == "capsule":
            verts, faces = capsule_mesh(size[0], size[1])
        elif kind == "plane":
            # Infinite planes (size 0) get a finite patch.
            size = np.array([size[0] or INFINITE_PLANE_HALF, size[1] or INFINITE_PLANE_HALF, size[2]])
        return GeomSpec(g, body, kind, size, rgba, local, _intrinsic(kind, size), path, verts, faces)

    def body_poses(self, data: mujoco.MjData, ids: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World positions (n, 3) and quaternions (n, 4, w x y z) of bodies ``ids`` (default: the moving ones).

        Args:
            data: MjData whose kinematics are current (after mj_forward/mj_step).
            ids: body indices; None for :attr:`moving_ids`.
        """
        ids = self.moving_ids if ids is None else ids
        return data.xpos[ids].copy(), data.xquat[ids].copy()

    def body_matrices(self, data: mujoco.MjData, ids: np.ndarray | None = None) -> np.ndarray:
        """World transforms (n, 4, 4) of bodies ``ids`` (default: the moving ones), from xpos/xmat.

        Args:
            data: MjData whose kinematics are current.
            ids: body indices; None for :attr:`moving_ids`.
        """
        ids = self.moving_ids if ids is None else ids
        out = np.zeros((len(ids), 4, 4))
        out[:, :3, :3] = data.xmat[ids].reshape(-1, 3, 3)
        out[:, :3, 3] = data.xpos[ids]
        out[:, 3, 3] = 1.0
        return out
