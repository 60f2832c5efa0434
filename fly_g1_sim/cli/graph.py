"""A short-lived rclpy node for the `ros2` verbs, and graph discovery helpers."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from typing import Any

from fly_g1_sim.signals import sigterm_raises


@contextlib.contextmanager
def cli_node(verb: str) -> Iterator[Any]:
    """Initialise rclpy and yield an anonymous node; always shuts down. rclpy installs no signal handlers
    here: SIGINT raises KeyboardInterrupt and SIGTERM :class:`fly_g1_sim.signals.Terminated` in the main
    thread (a spin returns within its 50 ms wait), so the node is destroyed and the verb exits quietly
    (130 or 143, :func:`fly_g1_sim.cli.ros2._guard`) instead of dying in a spin of a shut-down context."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    with sigterm_raises():
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = rclpy.create_node(
                f"_ros2cli_{verb}_{os.getpid()}", start_parameter_services=False, enable_rosout=False
            )
            try:
                yield node
            finally:
                node.destroy_node()
        finally:
            rclpy.try_shutdown()


def spin_for(node: Any, seconds: float) -> None:
    """Process callbacks of ``node`` for ``seconds`` of wall time."""
    import rclpy

    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        rclpy.spin_once(node, timeout_sec=min(0.05, left))


def wait_for(node: Any, predicate: Callable[[], Any], timeout: float) -> Any:
    """Spin until ``predicate()`` returns something truthy (returned) or ``timeout`` seconds pass (None)."""
    end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= end:
            return None
        spin_for(node, 0.05)


def settle_discovery(
    node: Any, lister: Callable[[], list], minimum: float = 2.0, quiet: float = 1.0, maximum: float = 6.0
) -> list:
    """Spin until ``lister()`` has been stable for ``quiet`` s (after ``minimum`` s, at most ``maximum`` s).

    Discovery over the loopback unicast profile takes about 1-2 s; there is no daemon to ask.
    """
    start = time.monotonic()
    last, last_change = lister(), start
    while True:
        spin_for(node, 0.1)
        now = time.monotonic()
        current = lister()
        if current != last:
            last, last_change = current, now
        settled = current and now - start >= minimum and now - last_change >= quiet
        if now - start >= maximum or settled:
            return current


def is_hidden(name: str) -> bool:
    """Names starting with an underscore in any segment are hidden in ros2cli listings."""
    return any(part.startswith("_") for part in name.split("/") if part)


def unserved_peers(node: Any, topic: str, qos: Any, publisher: bool) -> list[str] | None:
    """Nodes on ``topic`` none of whose subscriptions (``publisher`` True: we publish with ``qos``) or
    publishers (we subscribe with ``qos``) is QoS-compatible with us: no message flows between us. None
    while the graph shows no incompatible endpoint, or an endpoint whose node is not known yet (discovery of
    node names lags the QoS event)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    def compatible(offered: Any, requested: Any) -> bool:  # the two policies the verbs choose
        if offered.reliability == ReliabilityPolicy.BEST_EFFORT:
            if requested.reliability == ReliabilityPolicy.RELIABLE:
                return False
        volatile = offered.durability == DurabilityPolicy.VOLATILE
        return not (volatile and requested.durability == DurabilityPolicy.TRANSIENT_LOCAL)

    infos = (
        node.get_subscriptions_info_by_topic(topic) if publisher else node.get_publishers_info_by_topic(topic)
    )
    served: dict[str, bool] = {}
    seen_bad = False
    for info in infos:
        pair = (qos, info.qos_profile) if publisher else (info.qos_profile, qos)
        ok = compatible(*pair)
        if (
            not info.node_name
            or info.node_name.startswith("_NODE_NAME_UNKNOWN")
            or (info.node_name == "_CREATED_BY_BARE_DDS_APP_")
        ):
            return None
        key = info.node_namespace.rstrip("/") + "/" + info.node_name
        served[key] = served.get(key, False) or ok
        seen_bad = seen_bad or not ok
    if not seen_bad:
        return None
    return sorted(name for name, ok in served.items() if not ok and not is_hidden(name))


def incompatible_qos_events(node: Any, topic: str, qos: Any, publisher: bool) -> Any:
    """Event callbacks for a verb's publisher (``publisher`` True) or subscription on ``topic`` with
    ``qos`` that print ros2cli's warning to stderr when a peer with incompatible QoS is discovered, naming
    the last incompatible policy and the nodes no message flows with (a node with another, compatible
    subscription or publisher on the topic is served and not named; with none left, nothing is printed)."""
    import sys

    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    from rclpy.qos import qos_policy_name_from_kind

    def warn(event: Any) -> None:
        end = time.monotonic() + 2.0
        while (peers := unserved_peers(node, topic, qos, publisher)) is None and time.monotonic() < end:
            time.sleep(0.05)  # the graph cache is filled by discovery threads, not by spinning
        if peers == []:
            return
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        if publisher:
            text = (
                f"New subscription discovered on topic '{topic}', requesting incompatible QoS. "
                "No messages will be sent to it."
            )
        else:
            text = (
                f"New publisher discovered on topic '{topic}', offering incompatible QoS. "
                "No messages will be received from it."
            )
        who = f" (node {', '.join(peers)})" if peers else ""
        sys.stderr.write(f"[WARN] {text} Last incompatible policy: {policy}{who}\n")
        sys.stderr.flush()

    if publisher:
        return PublisherEventCallbacks(incompatible_qos=warn)
    return SubscriptionEventCallbacks(incompatible_qos=warn)
