"""No socket of the project's processes is bound outside 127.0.0.1 (the loopback-only DDS profile): every
node (sim_node, policy_node, intervention_node, foxglove_bridge with a client subscribed), the recorder
(`ros2 bag record`) and a `ros2 topic pub`, after they have discovered each other."""

from __future__ import annotations

import re

import psutil
import pytest

pytestmark = pytest.mark.ros

RECORDED = ("/joint_states", "/fly_g1/joint_targets", "/fly_g1/intervention/state", "/fly_g1/events")
"""Topics of sim_node, policy_node (targets, intervention state) and sim_node + intervention_node (events):
once the recorder subscribed to all, every process has discovered the others and opened its sockets."""


def _inet_sockets(pid: int) -> list:
    sockets = []
    try:
        root = psutil.Process(pid)
        for proc in [root, *root.children(recursive=True)]:
            sockets += proc.net_connections(kind="inet")
    except psutil.NoSuchProcess:
        pass
    return sockets


def _off_loopback(sockets: list) -> list:
    return [
        (s.laddr, s.raddr)
        for s in sockets
        if s.laddr.ip != "127.0.0.1" or (s.raddr and s.raddr.ip != "127.0.0.1")
    ]


def test_every_node_and_the_recorder_bind_only_loopback(ros_env, procs, tmp_path):
    from test_support.foxglove_client import FoxgloveClient

    started = {
        "sim_node": procs.start_node("sim_node", ros_env, "sim_node ready", mode="realtime"),
        "policy_node": procs.start_node("policy_node", ros_env, "policy_node ready", controller="hold"),
        "intervention_node": procs.start_node("intervention_node", ros_env, "intervention_node started"),
        "foxglove_bridge": procs.start_node("foxglove_bridge", ros_env, "foxglove_bridge ready", port=0),
    }
    started["ros2 topic pub"] = procs.start(
        ["ros2", "topic", "pub", "-r", "5", "/fly_g1_loop", "std_msgs/msg/String", "{}"], ros_env
    )
    rec = procs.start(["ros2", "bag", "record", "-a", "-o", str(tmp_path / "bag")], ros_env)
    for topic in (*RECORDED, "/fly_g1_loop"):
        assert rec.wait_for_output(f"subscribed to {topic} ", 60), rec.output()
    started["recorder"] = rec
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", started["foxglove_bridge"].output()).group(1))
    client = FoxgloveClient(f"ws://127.0.0.1:{port}")
    try:  # the bridge has discovered the graph and subscribes /joint_states in ROS for its client
        assert client.wait_for_channel("/joint_states", timeout=30), sorted(client.channels)
        client.subscribe("/joint_states")
        assert client.poll(30) is not None, started["foxglove_bridge"].output()
        sockets = {name: _inet_sockets(p.proc.pid) for name, p in started.items()}
    finally:
        client.close()
    assert all(sockets.values()), {name: len(s) for name, s in sockets.items()}  # each has DDS sockets
    bad = {name: _off_loopback(s) for name, s in sockets.items() if _off_loopback(s)}
    assert not bad, f"sockets off loopback: {bad}"
