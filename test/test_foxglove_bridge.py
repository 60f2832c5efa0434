"""foxglove_bridge: the pure core (channels, schemas, subscription counts) and the node against a real client
of the Foxglove WebSocket protocol while the reference walker walks in lockstep."""

from __future__ import annotations

import re

import pytest

from fly_g1_sim.foxglove_core import BridgeCore

ADVANCE = 0.3
"""(m) how far the walking pelvis must move along x after the first client dropped out."""


def test_discover_makes_channels_with_full_ros2msg_schemas_once():
    core = BridgeCore()
    graph = [("/tf", ["tf2_msgs/msg/TFMessage"]), ("/joint_states", ["sensor_msgs/msg/JointState"])]
    new = core.discover(graph)
    assert [s.topic for s in new] == ["/tf", "/joint_states"]
    tf = core.channels["/tf"].schema.decode()
    assert "geometry_msgs/TransformStamped[] transforms" in tf.split("=" * 80)[0]
    assert "MSG: geometry_msgs/TransformStamped" in tf and "MSG: std_msgs/Header" in tf
    assert core.discover(graph) == []


def test_topics_without_a_definition_are_skipped_with_the_reason():
    core = BridgeCore()
    assert core.discover([("/x", ["no_such_pkg/msg/Thing"])]) == []
    assert "no_such_pkg" in core.skipped["/x"]
    assert core.discover([("/x", ["no_such_pkg/msg/Thing"])]) == []


def test_excluded_topics_are_not_bridged():
    core = BridgeCore(exclude=lambda t: t.startswith("/_"))
    assert core.discover([("/_hidden", ["std_msgs/msg/String"])]) == []
    assert "/_hidden" not in core.channels


def test_ros_subscription_lives_while_any_client_subscribes():
    core = BridgeCore()
    core.discover([("/tf", ["tf2_msgs/msg/TFMessage"])])
    assert core.subscribe(1, "/tf") is True  # first client: create
    assert core.subscribe(2, "/tf") is False
    assert core.unsubscribe(1, "/tf") is False  # client 2 still there
    assert core.wanted("/tf")
    assert core.unsubscribe(2, "/tf") is True  # last one gone: destroy
    assert not core.wanted("/tf")
    assert core.unsubscribe(2, "/tf") is False  # repeated unsubscribe (disconnect after unsubscribe)


# ------------------------------------------------------------------------------------------- live


def _pelvis_x(payload: bytes) -> float:
    from rclpy.serialization import deserialize_message
    from tf2_msgs.msg import TFMessage

    msg = deserialize_message(payload, TFMessage)
    t = msg.transforms[0]
    assert t.child_frame_id == "pelvis"
    return t.transform.translation.x


def _collect_x(client, n: int, timeout: float) -> list[float]:
    out: list[float] = []
    while len(out) < n:
        item = client.poll(timeout)
        assert item is not None, f"no /tf message within {timeout} s (got {len(out)})"
        topic, _, payload = item
        if topic == "/tf":
            out.append(_pelvis_x(payload))
    return out


@pytest.mark.ros
def test_live_tf_over_websocket_advances_and_survives_a_dropped_client(procs, ros_env):
    import psutil

    from test_support.foxglove_client import FoxgloveClient

    procs.start_node("sim_node", ros_env, "sim_node ready", mode="lockstep", terrain="flat", max_steps=0)
    procs.start_node("policy_node", ros_env, "policy_node ready", controller="reference", timeout=60)
    bridge = procs.start_node("foxglove_bridge", ros_env, "foxglove_bridge ready", port=0)
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.output()).group(1))

    listening = [
        c.laddr
        for c in psutil.Process(bridge.proc.pid).net_connections(kind="tcp")
        if c.status == psutil.CONN_LISTEN
    ]
    assert listening and all(a.ip == "127.0.0.1" for a in listening), listening

    url = f"ws://127.0.0.1:{port}"
    first = FoxgloveClient(url)
    try:
        assert first.wait_for_channel("/tf", timeout=30), sorted(first.channels)
        ch = first.channels["/tf"]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == (
            "cdr",
            "tf2_msgs/msg/TFMessage",
            "ros2msg",
        )
        first.subscribe("/tf")
        xs = _collect_x(first, 10, timeout=60)
    finally:
        first.close_abruptly()  # mid-stream: no unsubscribe, no closing handshake

    second = FoxgloveClient(url)
    try:
        assert second.wait_for_channel("/robot_description", timeout=30), sorted(second.channels)
        second.subscribe("/tf")
        second.subscribe("/robot_description")
        description = None
        later: list[float] = []
        while description is None or not later or later[-1] <= xs[-1] + ADVANCE:
            item = second.poll(60)
            assert item is not None, (description is not None, later[-3:], xs[-1], bridge.output()[-2000:])
            topic, _, payload = item
            if topic == "/tf":
                later.append(_pelvis_x(payload))
            elif topic == "/robot_description":
                from rclpy.serialization import deserialize_message
                from std_msgs.msg import String

                description = deserialize_message(payload, String).data
        assert "<robot" in description  # latched: delivered on subscription
        assert later[-1] > xs[-1] + ADVANCE  # the pelvis frame advanced: the robot walks
    finally:
        second.close()
    assert bridge.proc.poll() is None, bridge.output()
