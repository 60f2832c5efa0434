"""recorder_node / `ros2 bag record` against a live sim_node: all topics with their QoS, SIGKILL
durability, an unwritable output, topics that appear later, clean close on SIGINT."""

from __future__ import annotations

import os
import signal
import time

import pytest

from test_support.bagwait import wait_for_bag

pytestmark = pytest.mark.ros


def start_recorder(procs, env, bag, *extra):
    rec = procs.start(["ros2", "bag", "record", "-o", str(bag), *(extra or ("-a",))], env)
    assert rec.wait_for_output("recording to", 30), rec.output()
    return rec


def start_sim(procs, env):
    cmd = ["ros2", "run", "fly_g1_sim", "sim_node", "--ros-args", "-p", "mode:=realtime"]
    sim = procs.start([*cmd, "-p", "hold_for_policy:=false"], env)  # no policy: the episode runs
    assert sim.wait_for_output("sim_node ready", 30), sim.output()
    return sim


def test_records_the_live_sim_with_latched_topics(ros_env, procs, tmp_path):
    from test_bag_writer import anyreader_messages

    bag = tmp_path / "bag"
    rec = start_recorder(procs, ros_env, bag)
    sim = start_sim(procs, ros_env)  # starts after the recorder: its topics are discovered at run time
    assert rec.wait_for_output("subscribed to /joint_states", 20), rec.output()
    wanted = ("/joint_states", "/imu", "/clock", "/fly_g1/odom", "/fly_g1/events", "/cmd_vel")
    wait_for_bag(bag, lambda c: all(c.get(t) for t in wanted) and c["/joint_states"] >= 100, 60)
    procs.stop(sim)
    assert procs.stop(rec) == 0, rec.output()
    assert "dropped 0" in rec.output(), rec.output()
    msgs = anyreader_messages(bag)
    for topic in wanted:
        assert topic in msgs, (topic, sorted(msgs))
    assert len(msgs["/joint_states"]) >= 100  # >= 2 s of 50 Hz
    assert msgs["/fly_g1/events"][0][1].kind == 0  # the RESET event, latched
    from fly_g1_sim.bag.reader import open_bag

    info = open_bag(bag).info
    qos = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
        for t in info["topics_with_message_count"]
    }
    assert qos["/fly_g1/events"][0]["durability"] == "transient_local"
    assert qos["/joint_states"][0]["durability"] == "volatile"


def test_sigkill_keeps_the_bag_readable(ros_env, procs, tmp_path):
    from test_bag_writer import anyreader_messages

    from fly_g1_sim.bag.reader import open_bag
    from fly_g1_sim.bag.recover import reindex

    bag = tmp_path / "bag"
    sim = start_sim(procs, ros_env)
    rec = start_recorder(procs, ros_env, bag)
    assert rec.wait_for_output("subscribed to /joint_states", 20), rec.output()
    before = wait_for_bag(bag, lambda c: c.get("/joint_states", 0) >= 150, 60)
    os.killpg(rec.proc.pid, signal.SIGKILL)
    rec.proc.wait(timeout=5)
    procs.stop(sim)
    opened = open_bag(bag)  # metadata.yaml is there and valid
    claimed = opened.metadata_counts()
    scans = opened.scan()
    got = scans[0].counts
    assert got["/joint_states"] >= max(150, before.get("/joint_states", 0)), (before, got)  # flushed = kept
    # metadata.yaml is rewritten after each chunk: it matches the file, or is one chunk behind if the kill
    # fell between the two writes
    assert all(claimed.get(t, 0) <= n for t, n in got.items()), (claimed, got)
    assert sum(got.values()) - sum(claimed.values()) <= 400, (claimed, got)
    reindex(bag)
    assert open_bag(bag).metadata_counts() == {t: n for t, n in got.items() if n}
    assert len(anyreader_messages(bag)["/joint_states"]) == got["/joint_states"]


def test_unwritable_output_is_a_clear_error(ros_env, procs, tmp_path):
    (tmp_path / "file").write_text("not a folder")
    rec = procs.start(["ros2", "bag", "record", "-a", "-o", str(tmp_path / "file" / "bag")], ros_env)
    assert rec.proc.wait(timeout=30) == 1
    assert "cannot create the bag folder" in rec.output() and "file/bag" in rec.output(), rec.output()


def test_topics_that_appear_later_are_recorded(ros_env, procs, tmp_path):
    from std_msgs.msg import String
    from test_bag_writer import anyreader_messages

    from test_support.rosclient import RosClient

    bag = tmp_path / "bag"
    rec = start_recorder(procs, ros_env, bag, "-a", "-x", "^/rosout$")
    with RosClient(ros_env) as client:
        pub = client.publisher("/late/topic", String)
        assert rec.wait_for_output("subscribed to /late/topic", 15), rec.output()
        assert client.wait_for_subscribers("/late/topic", timeout=15)
        for i in range(20):
            pub.publish(String(data=f"m{i}"))
            time.sleep(0.02)
        wait_for_bag(bag, lambda c: c.get("/late/topic", 0) >= 20, 30)
    assert procs.stop(rec) == 0
    msgs = anyreader_messages(bag)
    assert [m.data for _, m in msgs["/late/topic"]] == [f"m{i}" for i in range(20)]
    assert "/rosout" not in msgs


def test_explicit_topics_only(ros_env, procs, tmp_path):
    from test_bag_writer import anyreader_messages

    bag = tmp_path / "bag"
    rec = start_recorder(procs, ros_env, bag, "/clock", "/fly_g1/events")
    sim = start_sim(procs, ros_env)
    assert rec.wait_for_output("subscribed to /clock", 20), rec.output()
    wait_for_bag(bag, lambda c: c.get("/clock", 0) >= 1 and c.get("/fly_g1/events", 0) >= 1, 30)
    procs.stop(sim)
    assert procs.stop(rec) == 0
    assert set(anyreader_messages(bag)) == {"/clock", "/fly_g1/events"}
