"""The mirrored scene matches MuJoCo: every geom's world transform, as the browser would compose it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import gddpg

pytest.importorskip("meshcat")

from gddpg.viz import MeshcatViewer, OverlayOptions, SceneModel, wire  # noqa: E402
from gddpg.viz.scene import Y_TO_Z, capsule_mesh  # noqa: E402

ALL_KINDS_XML = """
<mujoco>
  <asset>
    <mesh name="tetra" vertex="0 0 0  0.05 0 0  0 0.04 0  0 0 0.03"/>
    <material name="green" rgba="0.1 0.8 0.2 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.1"/>
    <geom name="fixed box" type="box" size="0.1 0.05 0.02" pos="0.3 0 0.02" euler="0 0 20"/>
    <body name="arm" pos="0 0 0.3" euler="10 20 30">
      <joint type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0.2 0.05 0.1" size="0.02"/>
      <geom type="cylinder" size="0.03 0.05" pos="0.1 0 0" euler="30 40 50"/>
      <body name="ball" pos="0.2 0 0">
        <joint type="ball"/>
        <geom type="ellipsoid" size="0.03 0.02 0.01" euler="5 15 25" material="green"/>
        <geom type="sphere" size="0.015" pos="0 0.05 0"/>
        <body name="slide/r" pos="0 0 0.1">
          <joint type="slide" axis="1 1 0"/>
          <geom type="box" size="0.01 0.02 0.03"/>
        </body>
      </body>
    </body>
    <body name="free" pos="0.2 0.3 0.4">
      <freejoint/>
      <geom type="mesh" mesh="tetra" pos="0.01 0.02 0.03" euler="0 90 0"/>
    </body>
    <body name="mocap" mocap="true" pos="0.5 0.5 0.1">
      <geom type="cylinder" size="0.02 0.04" euler="90 0 0"/>
    </body>
  </worldbody>
</mujoco>
"""


class RecordingServer:
    """Stands in for the meshcat server: keeps every message the viewer sends."""

    web_url = "http://127.0.0.1:0/static/"
    dropped = 0

    def __init__(self):
        self.messages: list[tuple[str, str, bytes]] = []

    def send(self, messages, force=False):
        self.messages += messages
        return True

    def close(self):
        pass


def browser_tree(messages) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
    """Apply the messages as meshcat's browser does: last transform and object per path."""
    transforms: dict[str, np.ndarray] = {}
    objects: dict[str, dict] = {}
    for kind, path, data in messages:
        cmd = wire.unpack(data)
        assert cmd["type"] == kind and cmd["path"] == path
        if kind == "set_transform":
            transforms[path] = np.array(cmd["matrix"], dtype=float).reshape(4, 4).T  # column-major on the wire
        elif kind == "set_object":
            objects[path] = cmd["object"]
        elif kind == "delete":
            for key in [k for k in transforms if k.startswith(path)]:
                del transforms[key]
    return transforms, objects


def world_of(path: str, transforms: dict[str, np.ndarray]) -> np.ndarray:
    """A node's world transform: the product of its ancestors' transforms (meshcat paths nest)."""
    parts = path.strip("/").split("/")
    out = np.eye(4)
    for i in range(1, len(parts) + 1):
        out = out @ transforms.get("/" + "/".join(parts[:i]), np.eye(4))
    return out


def random_motion(model, data, rng):
    data.qpos[:] = rng.uniform(-np.pi, np.pi, model.nq)
    mujoco.mj_normalizeQuat(model, data.qpos)
    if model.nmocap:
        data.mocap_pos[:] = rng.uniform(-0.5, 0.5, (model.nmocap, 3))
        q = rng.normal(size=(model.nmocap, 4))
        data.mocap_quat[:] = q / np.linalg.norm(q, axis=1, keepdims=True)
    mujoco.mj_kinematics(model, data)


def check_geoms(viewer, model, data, messages):
    transforms, objects = browser_tree(messages)
    kinds = set()
    for spec in viewer.scene.geoms:
        world = world_of(spec.path, transforms)
        np.testing.assert_allclose(world[:3, 3], data.geom_xpos[spec.geom_id], atol=1e-9, rtol=0)
        np.testing.assert_allclose(world[:3, :3], data.geom_xmat[spec.geom_id].reshape(3, 3), atol=1e-9, rtol=0)
        # The drawn primitive: the geom frame times the object's own matrix (column-major too).
        intrinsic = np.array(objects[spec.path]["object"]["matrix"]).reshape(4, 4).T
        shape = world @ intrinsic
        rot = data.geom_xmat[spec.geom_id].reshape(3, 3)
        if spec.kind == "cylinder":  # three.js's axis (y) must be MuJoCo's (z)
            np.testing.assert_allclose(shape[:3, 1], rot[:, 2], atol=1e-9, rtol=0)
            geometry = objects[spec.path]["geometries"][0]
            assert geometry["height"] == pytest.approx(2 * model.geom_size[spec.geom_id, 1])
            assert geometry["radiusTop"] == pytest.approx(model.geom_size[spec.geom_id, 0])
        if spec.kind == "ellipsoid":
            np.testing.assert_allclose(np.linalg.norm(shape[:3, :3], axis=0), model.geom_size[spec.geom_id], atol=1e-12)
        if spec.kind == "capsule":
            z = spec.vertices[:, 2]
            assert z.max() == pytest.approx(model.geom_size[spec.geom_id, 0] + model.geom_size[spec.geom_id, 1])
        kinds.add(spec.kind)
    return kinds


@pytest.mark.parametrize("source", ["all-kinds", "lego-2x2"])
def test_mirrored_geoms_match_mujoco_after_random_motion(source):
    if source == "lego-2x2":
        env = gddpg.make_env("lego-2x2")
        model, data = env.model, env.data
    else:
        model = mujoco.MjModel.from_xml_string(ALL_KINDS_XML)
        data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    server = RecordingServer()
    viewer = MeshcatViewer(model, data, server=server, overlays=OverlayOptions(contacts=False))
    rng = np.random.default_rng(0)
    for _ in range(5):
        random_motion(model, data, rng)
        before = len(server.messages)
        assert viewer.update(data)
        sent = server.messages[before:]
        # An update sends body poses only (plus overlay nodes): never geometry.
        assert {k for k, _, _ in sent} <= {"set_transform", "set_property"}
        body_paths = {p for k, p, _ in sent if k == "set_transform" and "/bodies/" in p}
        assert body_paths <= {viewer.scene.body_paths[b] for b in viewer.scene.moving_ids}
        kinds = check_geoms(viewer, model, data, server.messages)
    if source == "all-kinds":
        assert kinds == {"plane", "box", "capsule", "cylinder", "ellipsoid", "sphere", "mesh"}
    else:
        assert {"box", "cylinder", "capsule", "plane"} <= kinds
        red = [s for s in viewer.scene.geoms if np.allclose(s.rgba, [0.85, 0.10, 0.10, 1.0])]
        assert red, "the brick's geoms keep the model's colour"


def test_scene_model_structure():
    model = mujoco.MjModel.from_xml_string(ALL_KINDS_XML)
    scene = SceneModel(model)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in scene.moving_ids]
    assert names == ["arm", "ball", "slide/r", "free", "mocap"]  # world is static, the mocap body moves
    assert all("/" not in p.split("/bodies/")[1] for p in scene.body_paths), "names with '/' are escaped"
    green = [s for s in scene.geoms if s.kind == "ellipsoid"][0]
    np.testing.assert_allclose(green.rgba, [0.1, 0.8, 0.2, 1.0], atol=1e-6)  # material colour
    np.testing.assert_allclose(Y_TO_Z[:3, 1], [0, 0, 1])
    with pytest.raises(ValueError, match="groups"):
        SceneModel(model, groups=(7,))
    with pytest.raises(ValueError, match="model"):
        SceneModel("not a model")


def test_capsule_mesh_is_closed_and_outward():
    verts, faces = capsule_mesh(0.02, 0.05, segments=12, rings=4)
    # Each face's normal points away from the axis (outward winding).
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    normals = np.cross(b - a, c - a)
    centre = (a + b + c) / 3
    radial = centre - np.clip(centre[:, 2:3], -0.05, 0.05) * np.array([0, 0, 1.0])
    area = np.linalg.norm(normals, axis=1)
    ok = area > 1e-12
    assert np.all(np.einsum("ij,ij->i", normals[ok], radial[ok]) > 0)
    with pytest.raises(ValueError, match="radius"):
        capsule_mesh(0.0, 0.1)


def test_transform_packer_matches_generic_msgpack():
    rng = np.random.default_rng(1)
    mats = rng.normal(size=(3, 4, 4))
    packer = wire.TransformPacker(["/a", "/b/c", "/" + "x" * 300])
    for path, data, mat in zip(packer.paths, packer.pack(mats), mats, strict=True):
        assert wire.unpack(data) == wire.set_transform(path, mat)
