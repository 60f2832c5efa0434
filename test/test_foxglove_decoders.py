"""Foxglove's own decoders read sim_node's visualisation topics: a bag of a short lockstep episode, opened
with @mcap/core and decoded with @foxglove/rosmsg + @foxglove/rosmsg2-serialization (test/js/decode.mjs,
run by Node.js), names the pelvis frame on /tf, carries the URDF whose links every /tf frame is, and the
terrain's markers."""

from __future__ import annotations

import json
import subprocess

import pytest

STEPS = 25
TERRAIN = "upstairs"
TOPICS = ("/tf", "/tf_static", "/robot_description", "/fly_g1/terrain")


@pytest.fixture(scope="module")
def node():
    from test_support.nodejs import require_node_packages

    return require_node_packages()


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """The MCAP file of a 25-call lockstep episode on upstairs, answered by the in-test Responder."""
    from test_support.lockstep_bag import record_lockstep_episode

    out = tmp_path_factory.mktemp("foxglove_decoders") / "bag"
    record_lockstep_episode(out, TERRAIN, STEPS, list(TOPICS))
    (mcap,) = sorted(out.glob("*.mcap"))
    return mcap


@pytest.fixture(scope="module")
def summary(node, bag) -> dict:
    from test_support.nodejs import JS_DIR

    done = subprocess.run(
        [node, str(JS_DIR / "decode.mjs"), str(bag)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.ros
def test_every_topic_decodes_without_trailing_bytes(summary):
    topics = summary["topics"]
    assert sorted(topics) == sorted(TOPICS)
    assert topics["/tf"]["schema"] == "tf2_msgs/msg/TFMessage"
    assert topics["/tf"]["messages"] >= STEPS
    for topic in ("/tf_static", "/robot_description", "/fly_g1/terrain"):
        assert topics[topic]["messages"] == 1, (topic, topics[topic])
    assert all(t["trailing"] == 0 for t in topics.values()), topics


@pytest.mark.ros
def test_tf_names_the_pelvis_and_only_urdf_links(summary):
    assert "pelvis" in summary["tf_frames"]
    assert summary["tf_transforms"] == 30
    assert set(summary["tf_parents"]) - set(summary["urdf_links"]) == {"world"}
    frames = set(summary["tf_frames"]) | set(summary["tf_static_frames"])
    assert frames <= set(summary["urdf_links"]), frames - set(summary["urdf_links"])
    pelvis = summary["pelvis"]
    assert 0.3 < pelvis["translation"]["z"] < 1.2, pelvis  # standing height, decoded as numbers


@pytest.mark.ros
def test_urdf_is_the_one_published(summary):
    from urdf_parser_py.urdf import URDF

    from fly_g1_sim.scene import robot_description

    xml = robot_description()
    assert summary["urdf_length"] == len(xml)
    assert summary["urdf_links"] == [link.name for link in URDF.from_xml_string(xml).links]


@pytest.mark.ros
def test_terrain_markers_count(summary):
    from fly_g1_sim.scene import terrain_markers
    from fly_g1_sim.terrain import make_terrain

    assert summary["marker_count"] == 1 + len(terrain_markers(make_terrain(TERRAIN)))
    assert summary["marker_actions"][0] == 3  # visualization_msgs/Marker DELETEALL first
    assert summary["marker_frames"] == ["world"]


@pytest.mark.parametrize("ci", ["", "true"])
def test_missing_node_skips_or_fails_under_ci(monkeypatch, ci):
    from test_support import nodejs

    monkeypatch.setattr(nodejs.shutil, "which", lambda name: None)
    monkeypatch.setenv("CI", ci)
    expected = pytest.fail.Exception if ci else pytest.skip.Exception
    with pytest.raises(expected, match=r"Node\.js and npm are needed"):
        nodejs.require_node_packages()
