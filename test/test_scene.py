"""fly_g1_sim.scene: TF tree, robot description and terrain markers, without DDS."""

from __future__ import annotations

import functools
import math
from pathlib import Path
from urllib.parse import unquote, urlparse

import mujoco
import numpy as np
import pytest

from fly_g1_sim.robot import build_model
from fly_g1_sim.runner import Simulator
from fly_g1_sim.scene import (
    WORLD_FRAME,
    FrameTree,
    TfPublisherCore,
    heightfield_triangles,
    marker_array_message,
    quat_mul,
    quat_rotate,
    robot_description,
    rpy_quat,
    static_tf_message,
    terrain_markers,
)
from fly_g1_sim.terrain import make_terrain, terrain_names


def _parse_urdf(xml: str):
    from urdf_parser_py.urdf import URDF

    return URDF.from_xml_string(xml)


def _origin(joint) -> tuple[list[float], list[float]]:
    """(xyz, rpy) of a parsed URDF joint; a missing <origin> is the identity."""
    if joint.origin is None:
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    return list(joint.origin.xyz or [0.0] * 3), list(joint.origin.rpy or [0.0] * 3)


@functools.cache
def _tree() -> FrameTree:
    model, _ = build_model(None)
    return FrameTree(model, robot_description())


@functools.cache
def _walked_sim() -> Simulator:
    """A simulator 0.4 s into an episode with random targets (a non-trivial pose), yaw 0.3 rad."""
    terrain = make_terrain("flat")
    sim = Simulator(terrain)
    sim.reset(terrain, speed=0.5, yaw=0.3)
    rng = np.random.default_rng(3)
    start = sim.data.ctrl.copy()
    for _ in range(20):
        sim.step(start + rng.normal(0.0, 0.3, size=start.shape))
    return sim


def _kinematics(sim: Simulator) -> mujoco.MjData:
    d = mujoco.MjData(sim.model)
    d.qpos[:] = sim.data.qpos
    mujoco.mj_kinematics(sim.model, d)
    return d


def test_pelvis_transform_is_the_simulations_base_pose():
    sim = _walked_sim()
    trans, quat = _tree().transforms(sim.data.qpos)
    assert (_tree().parents[0], _tree().children[0]) == (WORLD_FRAME, "pelvis")
    np.testing.assert_array_equal(trans[0], sim.base_pos())
    np.testing.assert_array_equal(quat[0], sim.base_quat())


def test_composing_the_chain_from_world_reproduces_mujocos_body_poses():
    sim = _walked_sim()
    tree = _tree()
    trans, quat = tree.transforms(sim.data.qpos)
    d = _kinematics(sim)
    world = {WORLD_FRAME: (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))}
    for k, (parent, child) in enumerate(zip(tree.parents, tree.children, strict=True)):
        tp, qp = world[parent]  # parents come before children
        world[child] = (tp + quat_rotate(qp, trans[k]), quat_mul(qp, quat[k]))
    for child, (t, q) in world.items():
        if child == WORLD_FRAME:
            continue
        b = sim.model.body(child).id
        np.testing.assert_allclose(t, d.xpos[b], atol=1e-12, err_msg=child)
        np.testing.assert_allclose(q * np.sign(q[0]), d.xquat[b] * np.sign(d.xquat[b][0]), atol=1e-12)


def test_every_jointed_mujoco_body_is_a_moving_frame():
    model, _ = build_model(None)
    jointed = {model.body(i).name for i in range(1, model.nbody) if model.body_jntnum[i] > 0}
    assert set(_tree().children) == jointed
    assert len(_tree().children) == 30


def test_moving_transforms_match_the_urdf_joints_at_the_simulated_angles():
    """Each relative transform = URDF joint origin * rotation about its axis by the joint angle."""
    sim = _walked_sim()
    tree = _tree()
    trans, quat = tree.transforms(sim.data.qpos)
    joints = {j.child: j for j in _parse_urdf(robot_description()).joints}
    for k, child in enumerate(tree.children[1:], start=1):
        j = joints[child]
        assert j.parent == tree.parents[k]
        assert j.type == "revolute"
        angle = float(sim.data.qpos[sim.model.joint(j.name).qposadr[0]])
        axis = np.asarray(j.axis, dtype=float)
        q_axis = np.concatenate([[math.cos(0.5 * angle)], math.sin(0.5 * angle) * axis])
        xyz, rpy = _origin(j)
        want_q = quat_mul(rpy_quat(rpy), q_axis)
        np.testing.assert_allclose(trans[k], xyz, atol=1e-5, err_msg=child)
        np.testing.assert_allclose(abs(float(np.dot(quat[k], want_q))), 1.0, atol=1e-6, err_msg=child)


def test_static_frames_are_the_urdfs_fixed_joints():
    joints = {j.child: j for j in _parse_urdf(robot_description()).joints if j.type == "fixed"}
    tree = _tree()
    assert {s.child for s in tree.static} == set(joints)
    for s in tree.static:
        j = joints[s.child]
        assert s.parent == j.parent
        xyz, rpy = _origin(j)
        np.testing.assert_allclose(s.translation, xyz, atol=1e-6, err_msg=s.child)
        q = rpy_quat(rpy)
        np.testing.assert_allclose(abs(float(np.dot(s.quat, q))), 1.0, atol=1e-6, err_msg=s.child)


def test_robot_description_meshes_are_absolute_file_uris_that_exist():
    urdf = _parse_urdf(robot_description())
    names = [
        v.geometry.filename for link in urdf.links for v in link.visuals if hasattr(v.geometry, "filename")
    ]
    assert names
    for name in names:
        uri = urlparse(name)
        assert uri.scheme == "file", name
        assert Path(unquote(uri.path)).is_file(), name


def test_urdf_names_every_tf_frame():
    links = {link.name for link in _parse_urdf(robot_description()).links}
    assert set(_tree().frames) <= links


def test_tf_message_carries_the_transforms_of_the_state():
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    sim = _walked_sim()
    tree = _tree()
    core = TfPublisherCore(tree, TFMessage, TransformStamped)
    msg = core.fill(sim.data.qpos, Time(sec=3, nanosec=250))
    trans, quat = tree.transforms(sim.data.qpos)
    assert [t.child_frame_id for t in msg.transforms] == list(tree.children)
    assert [t.header.frame_id for t in msg.transforms] == list(tree.parents)
    got_t = np.array(
        [
            [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]
            for t in msg.transforms
        ]
    )
    r = [t.transform.rotation for t in msg.transforms]
    got_q = np.array([[q.w, q.x, q.y, q.z] for q in r])
    np.testing.assert_array_equal(got_t, trans)
    np.testing.assert_array_equal(got_q, quat)
    assert all((t.header.stamp.sec, t.header.stamp.nanosec) == (3, 250) for t in msg.transforms)
    static = static_tf_message(tree, TFMessage, TransformStamped, Time(sec=0))
    assert [t.child_frame_id for t in static.transforms] == [s.child for s in tree.static]


@pytest.mark.parametrize("name", terrain_names())
def test_terrain_markers_have_a_floor_and_one_box_per_terrain_box(name):
    terrain = make_terrain(name)
    specs = terrain_markers(terrain)
    boxes = [s for s in specs if s.points is None]
    assert len(boxes) == 1 + len(terrain.boxes)
    floor = boxes[0]
    assert floor.position[2] + 0.5 * floor.scale[2] == pytest.approx(terrain.floor_z)
    for spec, box in zip(boxes[1:], terrain.boxes, strict=True):
        np.testing.assert_allclose(spec.position, box.center)
        np.testing.assert_allclose(spec.scale, 2.0 * np.asarray(box.half_size))
        # the box top centre (its +z face, rotated by the pitch) lies on the ground surface
        top = np.asarray(spec.position) + quat_rotate(
            np.asarray(spec.quat), np.array([0, 0, 0.5 * spec.scale[2]])
        )
        assert terrain.ground_height(top[0], top[1]) == pytest.approx(top[2], abs=1e-9)
    assert (terrain.heightfield is not None) == any(s.points is not None for s in specs)


def test_heightfield_triangles_lie_on_mujocos_surface():
    terrain = make_terrain("rough")
    tri = heightfield_triangles(terrain).reshape(-1, 3, 3)
    hf = terrain.heightfield
    assert tri.shape[0] == 2 * (hf.data.shape[0] - 1) * (hf.data.shape[1] - 1)
    verts = tri.reshape(-1, 3)
    np.testing.assert_allclose(verts[:, 2], terrain.ground_height(verts[:, 0], verts[:, 1]), atol=1e-9)
    # centroids test the split diagonal: the wrong one gives other heights inside the cells
    c = tri.mean(axis=1)
    np.testing.assert_allclose(c[:, 2], terrain.ground_height(c[:, 0], c[:, 1]), atol=1e-9)
    normal_z = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2]
    assert (normal_z > 0).all()  # counter-clockwise seen from above: the lit side faces up


def test_marker_array_clears_then_adds_unique_markers():
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    specs = terrain_markers(make_terrain("rough"))
    msg = marker_array_message(specs, MarkerArray, Marker, Point, Time(sec=0))
    assert msg.markers[0].action == Marker.DELETEALL
    added = msg.markers[1:]
    assert [m.id for m in added] == list(range(len(specs)))
    assert all(m.header.frame_id == WORLD_FRAME for m in msg.markers)
    tris = [m for m in added if m.type == Marker.TRIANGLE_LIST]
    assert len(tris) == 1 and len(tris[0].points) % 3 == 0 and len(tris[0].points) > 0


def test_cdr_encoder_equals_serializing_the_filled_message():
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from tf2_msgs.msg import TFMessage

    from fly_g1_sim.scene import TfCdrEncoder

    sim = _walked_sim()
    tree = _tree()
    encoder = TfCdrEncoder(tree, TFMessage, TransformStamped)
    want = TfPublisherCore(tree, TFMessage, TransformStamped).fill(
        sim.data.qpos, Time(sec=7, nanosec=123456789)
    )
    got = encoder.encode(sim.data.qpos, 7, 123456789)
    assert len(got) == len(bytes(serialize_message(want)))  # same layout (padding bytes are not defined)
    assert deserialize_message(got, TFMessage) == want
    other = encoder.encode(sim.data.qpos, 8, 1)  # a second call: only the stamp changes
    assert deserialize_message(other, TFMessage).transforms[5].header.stamp.sec == 8
