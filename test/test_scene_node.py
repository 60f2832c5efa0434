"""sim_node's visualisation topics, recorded: a bag of a short lockstep run holds /tf, /tf_static,
/robot_description and the terrain markers, readable with the standard ROS 2 Jazzy types (rosbags), and the
URDF it carries parses and names every frame /tf carries."""

from __future__ import annotations

import functools

import numpy as np
import pytest

pytestmark = pytest.mark.ros

STEPS = 25
TERRAIN = "upstairs"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A bag (rosbags messages by topic) of a 25-call lockstep episode on upstairs, answered by the
    in-test Responder."""
    from test_bag_writer import anyreader_messages

    from test_support.lockstep_bag import SCENE_TOPICS, record_lockstep_episode

    bag = tmp_path_factory.mktemp("scene") / "bag"
    record_lockstep_episode(bag, TERRAIN, STEPS, ["-a"], (*SCENE_TOPICS, "/fly_g1/odom"))
    return anyreader_messages(bag)


@functools.cache
def _urdf(xml: str):
    from urdf_parser_py.urdf import URDF

    return URDF.from_xml_string(xml)


def test_bag_has_tf_every_call(recorded):
    tf = recorded.get("/tf", [])
    assert len(tf) >= STEPS, sorted(recorded)
    assert all(len(msg.transforms) == 30 for _, msg in tf)


def test_bag_has_latched_description_static_tf_and_terrain(recorded):
    from fly_g1_sim.scene import terrain_markers
    from fly_g1_sim.terrain import make_terrain

    assert len(recorded.get("/robot_description", [])) == 1, sorted(recorded)
    assert len(recorded.get("/tf_static", [])) == 1
    markers = recorded["/fly_g1/terrain"][-1][1].markers
    assert len(markers) == 1 + len(terrain_markers(make_terrain(TERRAIN)))  # DELETEALL + one per spec


def test_urdf_from_the_bag_parses_and_names_every_tf_frame(recorded):
    urdf = _urdf(recorded["/robot_description"][0][1].data)
    links = {link.name for link in urdf.links}
    moving = {t.child_frame_id for t in recorded["/tf"][-1][1].transforms}
    static = {t.child_frame_id for t in recorded["/tf_static"][0][1].transforms}
    parents = {t.header.frame_id for t in recorded["/tf"][-1][1].transforms} - {"world"}
    assert moving | static | parents <= links
    assert urdf.get_root() == "pelvis"


def test_tf_pelvis_matches_odometry_at_each_stamp(recorded):
    def stamp(h):
        return (h.stamp.sec, h.stamp.nanosec)

    odom = {stamp(m.header): m.pose.pose for _, m in recorded["/fly_g1/odom"]}
    pelvis = {}
    for _, msg in recorded["/tf"]:
        t = msg.transforms[0]
        assert (t.header.frame_id, t.child_frame_id) == ("world", "pelvis")
        pelvis[stamp(t.header)] = t.transform
    common = sorted(set(odom) & set(pelvis))
    assert len(common) >= STEPS
    for k in common:
        p, tr = odom[k], pelvis[k]
        np.testing.assert_array_equal(
            [tr.translation.x, tr.translation.y, tr.translation.z], [p.position.x, p.position.y, p.position.z]
        )
        assert_same_rotation(_wxyz(tr.rotation), _wxyz(p.orientation))


def _wxyz(q) -> np.ndarray:
    return np.array([q.w, q.x, q.y, q.z])


def assert_same_rotation(a: np.ndarray, b: np.ndarray) -> None:
    """Quaternions ``a`` and ``b`` (w, x, y, z) are the same rotation: all four components equal, up to
    the sign of the whole quaternion (q and -q are one rotation)."""
    sign = 1.0 if float(np.dot(a, b)) >= 0.0 else -1.0
    np.testing.assert_array_equal(a, sign * b)


def test_the_rotation_check_compares_all_four_components_up_to_the_sign():
    q = np.array([0.9, 0.1, -0.2, 0.3742])
    assert_same_rotation(q, q)
    assert_same_rotation(q, -q)  # the same rotation
    for i in range(4):
        other = q.copy()
        other[i] = -other[i]  # one component flipped: another rotation
        with pytest.raises(AssertionError):
            assert_same_rotation(q, other)
