"""foxglove_bridge: the live ROS graph over the Foxglove WebSocket protocol (foxglove.websocket.v1).

Every topic of the graph (polled every ``discovery_period`` s) is advertised as a channel with encoding
``cdr`` and its ``ros2msg`` schema, so Foxglove (or any client of the protocol) decodes the ROS 2 messages
as they are: /tf, /tf_static, /robot_description and the terrain markers of sim_node draw the robot and
the ground in Foxglove's 3D panel. A topic is subscribed in ROS only while some client subscribes its
channel, with the QoS of its publishers (latched topics arrive on subscription). The server binds
127.0.0.1 only (``port``, default 8765); connect with ``ws://127.0.0.1:8765``.
"""

from __future__ import annotations

import queue
import time
from typing import Any

import foxglove
from rclpy.node import Node

from fly_g1_sim.bag.qos import profile_to_dict, subscription_qos
from fly_g1_sim.foxglove_core import MESSAGE_ENCODING, SCHEMA_ENCODING, BridgeCore, ChannelSpec
from fly_g1_sim.nodes.base import declare_parameters, run_node, usage
from fly_g1_sim.rosmsg import InterfaceError, resolve_type

NAME = "foxglove_bridge"
HOST = "127.0.0.1"
PARAM_HELP = {
    "port": "TCP port on 127.0.0.1 (0 = any free port)",
    "discovery_period": "[s] graph polling period",
    "include_hidden": "also bridge hidden topics",
    "qos_depth": "[messages] history depth of each ROS subscription",
    "message_backlog": "[messages] per-client send queue (foxglove-sdk; oldest message dropped when full)",
}


def _hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/"))


class _Listener(foxglove.websocket.ServerListener):
    """Hands the server's client events (called on the server's own threads) to the node's executor."""

    def __init__(self, events: queue.SimpleQueue) -> None:
        self._events = events

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self._events.put(("subscribe", int(client.id), str(channel.topic)))

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self._events.put(("unsubscribe", int(client.id), str(channel.topic)))


class FoxgloveBridge(Node):
    """The Foxglove WebSocket server of the graph (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.cfg = declare_parameters(self, NAME, NAME)
        port = int(self.cfg["port"])
        if not 0 <= port <= 65535:
            raise ValueError(f"parameter port must be in [0, 65535], got {port}")
        backlog = int(self.cfg["message_backlog"])
        if backlog < 1:
            raise ValueError(f"parameter message_backlog must be >= 1, got {backlog}")
        hidden = bool(self.cfg["include_hidden"])
        self.core = BridgeCore(exclude=(lambda t: False) if hidden else _hidden)
        self._events: queue.SimpleQueue = queue.SimpleQueue()
        self._channels: dict[str, foxglove.Channel] = {}
        self._subs: dict[str, Any] = {}
        self.server = foxglove.start_server(
            name="fly_g1",
            host=HOST,
            port=port,
            server_listener=_Listener(self._events),
            message_backlog_size=backlog,
        )
        self._discover()
        self.create_timer(float(self.cfg["discovery_period"]), self._discover)
        self.create_timer(0.05, self._apply_events)
        self.get_logger().info(f"foxglove_bridge ready: ws://{HOST}:{self.server.port}")

    def _discover(self) -> None:
        for spec in self.core.discover(self.get_topic_names_and_types()):
            self._advertise(spec)
        for topic, why in list(self.core.skipped.items()):
            self.get_logger().warning(f"not bridging {topic}: {why}", once=True)

    def _advertise(self, spec: ChannelSpec) -> None:
        schema = foxglove.Schema(name=spec.type_str, encoding=SCHEMA_ENCODING, data=spec.schema)
        self._channels[spec.topic] = foxglove.Channel(
            spec.topic, schema=schema, message_encoding=MESSAGE_ENCODING
        )

    def _apply_events(self) -> None:
        while True:
            try:
                op, client, topic = self._events.get_nowait()
            except queue.Empty:
                return
            if op == "subscribe" and self.core.subscribe(client, topic):
                self._subscribe(topic)
            elif op == "unsubscribe" and self.core.unsubscribe(client, topic):
                sub = self._subs.pop(topic, None)
                if sub is not None:
                    self.destroy_subscription(sub)

    def _subscribe(self, topic: str) -> None:
        spec = self.core.channels[topic]
        try:
            cls = resolve_type(spec.type_str)
        except InterfaceError as exc:
            self.get_logger().warning(f"cannot subscribe {topic}: {exc}")
            return
        profiles = [profile_to_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
        qos = subscription_qos(profiles, int(self.cfg["qos_depth"]))
        channel = self._channels[topic]
        self._subs[topic] = self.create_subscription(
            cls, topic, lambda data, c=channel: c.log(data, log_time=time.time_ns()), qos, raw=True
        )

    def destroy_node(self) -> None:
        self.server.stop()
        for channel in self._channels.values():
            channel.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run fly_g1_sim foxglove_bridge``: ``args`` is the command line (default ``sys.argv``)."""
    return run_node(
        NAME,
        FoxgloveBridge,
        lambda: usage(NAME, __doc__.split("\n\n")[0], NAME, NAME, PARAM_HELP),
        args,
    )
