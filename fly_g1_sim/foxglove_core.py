"""The ROS-free core of the Foxglove bridge: which graph topics become Foxglove channels, with what schema,
and which ROS subscriptions the clients' subscriptions call for.

A topic becomes a channel with message encoding ``cdr`` and a ``ros2msg`` schema (the message definition
with its dependencies, as rosbag2 stores it in MCAP: :func:`fly_g1_sim.bag.schema.definition`), so a
Foxglove client decodes the ROS 2 CDR bytes as they are. A ROS subscription exists only while at least one
client subscribes the channel (``wanted``), so an idle bridge adds no load to the publishers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.schema import definition

MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"


@dataclass(frozen=True)
class ChannelSpec:
    """One topic as a Foxglove channel."""

    topic: str
    type_str: str
    """``pkg/msg/Name``; also the schema name."""
    schema: bytes
    """The ``ros2msg`` schema text, UTF-8."""


@dataclass
class BridgeCore:
    """Topic discovery and subscription bookkeeping (thread-safety is the caller's: one thread uses it)."""

    exclude: Callable[[str], bool] = lambda topic: False
    """Topics never bridged (e.g. hidden ones)."""
    channels: dict[str, ChannelSpec] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    """Topic -> why it is not bridged (its type has no definition here)."""
    _clients: dict[str, set[int]] = field(default_factory=dict)

    def discover(self, names_and_types: list[tuple[str, list[str]]]) -> list[ChannelSpec]:
        """The channels to add for the graph's ``(topic, [type, ...])`` list: topics seen for the first
        time whose (first) type has a definition. Topics without one land in ``skipped`` once."""
        new = []
        for topic, types in names_and_types:
            if topic in self.channels or topic in self.skipped or not types or self.exclude(topic):
                continue
            type_str = types[0]
            try:
                text = definition(type_str)
            except BagError as exc:
                self.skipped[topic] = str(exc)
                continue
            spec = ChannelSpec(topic, type_str, text.encode("utf-8"))
            self.channels[topic] = spec
            new.append(spec)
        return new

    def subscribe(self, client: int, topic: str) -> bool:
        """Client ``client`` subscribed ``topic``; True when the ROS subscription must be created now."""
        holders = self._clients.setdefault(topic, set())
        first = not holders
        holders.add(client)
        return first and topic in self.channels

    def unsubscribe(self, client: int, topic: str) -> bool:
        """Client ``client`` left ``topic`` (unsubscribed or disconnected); True when the ROS subscription
        must be destroyed now (no client is left)."""
        holders = self._clients.get(topic, set())
        if client not in holders:
            return False
        holders.discard(client)
        return not holders

    def wanted(self, topic: str) -> bool:
        """Whether some client subscribes ``topic``."""
        return bool(self._clients.get(topic))
