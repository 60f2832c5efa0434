"""`ros2 topic list | echo | hz | pub`."""

from __future__ import annotations

import math
import statistics
import time
from collections import deque

from fly_g1_sim.cli.graph import (
    cli_node,
    incompatible_qos_events,
    is_hidden,
    settle_discovery,
    spin_for,
    wait_for,
)
from fly_g1_sim.rosmsg import parse_yaml_values, resolve_type, set_fields, to_yaml


def add_parser(sub) -> None:
    p = sub.add_parser("topic", help="inspect and publish topics")
    tsub = p.add_subparsers(dest="topic_verb", metavar="verb")
    lp = tsub.add_parser("list", help="list topics")
    lp.add_argument("-t", "--show-types", action="store_true")
    lp.add_argument("--include-hidden-topics", action="store_true")
    lp.set_defaults(func=list_topics)

    ep = tsub.add_parser("echo", help="print messages of a topic as YAML")
    ep.add_argument("topic_name")
    ep.add_argument("message_type", nargs="?", help="type (default: discovered from the graph)")
    ep.add_argument("--once", action="store_true", help="print one message and exit")
    ep.add_argument("--times", type=int, help="print N messages and exit")
    ep.add_argument("--no-arr", action="store_true", help="do not print array contents")
    ep.add_argument(
        "--timeout", type=float, default=10.0, help="seconds to wait for the topic to appear (default 10)"
    )
    ep.set_defaults(func=echo)

    hp = tsub.add_parser("hz", help="print the publishing rate of a topic")
    hp.add_argument("topic_name")
    hp.add_argument("-w", "--window", type=int, default=10000, help="window size in messages")
    hp.add_argument(
        "--timeout", type=float, default=10.0, help="seconds to wait for the topic to appear (default 10)"
    )
    hp.set_defaults(func=hz)

    pp = tsub.add_parser("pub", help="publish a message")
    pp.add_argument("topic_name")
    pp.add_argument("message_type")
    pp.add_argument("values", nargs="?", default="", help="message as YAML")
    pp.add_argument("-r", "--rate", type=float, default=1.0, help="publishing rate [Hz] (default 1)")
    pp.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    pp.add_argument("-t", "--times", type=int, help="publish N messages and exit")
    pp.add_argument(
        "-w",
        "--wait-matching-subscriptions",
        type=int,
        default=1,
        help="with --once/--times: wait for this many subscribers first (default 1)",
    )
    pp.set_defaults(func=pub)


def _abs(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def list_topics(args) -> int:
    with cli_node("topic") as node:

        def lister() -> list[tuple[str, tuple[str, ...]]]:
            return sorted((n, tuple(t)) for n, t in node.get_topic_names_and_types())

        for name, types in settle_discovery(node, lister):
            if is_hidden(name) and not args.include_hidden_topics:
                continue
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _discover_type(node, topic: str, timeout: float) -> str:
    def lookup() -> str | None:
        for name, types in node.get_topic_names_and_types():
            if name == topic and types:
                return types[0]
        return None

    found = wait_for(node, lookup, timeout)
    if not found:
        raise LookupError(f"topic '{topic}' does not appear to be published (waited {timeout:g} s)")
    return found


def _qos_for(node, topic: str):
    """QoS compatible with every publisher seen: reliable/transient-local only if all of them are."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def echo(args) -> int:
    topic = _abs(args.topic_name)
    limit = 1 if args.once else args.times
    with cli_node("topic_echo") as node:
        type_str = args.message_type or _discover_type(node, topic, args.timeout)
        msg_cls = resolve_type(type_str)
        wait_for(node, lambda: node.get_publishers_info_by_topic(topic), min(args.timeout, 3.0))
        count = 0

        def callback(msg) -> None:
            nonlocal count
            if limit is not None and count >= limit:
                return
            count += 1
            print(to_yaml(msg, no_arr=args.no_arr) + "---", flush=True)

        qos = _qos_for(node, topic)
        node.create_subscription(
            msg_cls,
            topic,
            callback,
            qos,
            event_callbacks=incompatible_qos_events(node, topic, qos, publisher=False),
        )
        while limit is None or count < limit:
            spin_for(node, 0.1)
    return 0


def hz(args) -> int:
    topic = _abs(args.topic_name)
    with cli_node("topic_hz") as node:
        type_str = _discover_type(node, topic, args.timeout)
        msg_cls = resolve_type(type_str)
        wait_for(node, lambda: node.get_publishers_info_by_topic(topic), min(args.timeout, 3.0))
        stamps: deque[float] = deque(maxlen=args.window + 1)
        node.create_subscription(
            msg_cls, topic, lambda _m: stamps.append(time.monotonic()), _qos_for(node, topic), raw=True
        )
        last_report = time.monotonic()
        while True:
            spin_for(node, 0.05)
            now = time.monotonic()
            if now - last_report < 1.0:
                continue
            last_report = now
            if len(stamps) < 2:
                print("no new messages", flush=True)
                continue
            periods = [b - a for a, b in zip(list(stamps)[:-1], list(stamps)[1:], strict=True)]
            mean = statistics.fmean(periods)
            std = statistics.pstdev(periods) if len(periods) > 1 else 0.0
            rate = 1.0 / mean if mean > 0 else math.inf
            print(
                f"average rate: {rate:.3f}\n\tmin: {min(periods):.3f}s max: {max(periods):.3f}s "
                f"std dev: {std:.5f}s window: {len(periods)}",
                flush=True,
            )


def pub(args) -> int:
    from rclpy.qos import QoSProfile

    topic = _abs(args.topic_name)
    msg_cls = resolve_type(args.message_type)
    msg = set_fields(msg_cls(), parse_yaml_values(args.values))
    limit = 1 if args.once else args.times
    with cli_node("topic_pub") as node:
        qos = QoSProfile(depth=10)
        events = incompatible_qos_events(node, topic, qos, publisher=True)
        publisher = node.create_publisher(msg_cls, topic, qos, event_callbacks=events)
        if limit is not None and args.wait_matching_subscriptions > 0:
            wait_for(
                node, lambda: publisher.get_subscription_count() >= args.wait_matching_subscriptions, 5.0
            )
        sent = 0
        while limit is None or sent < limit:
            print(
                f"publisher: beginning loop\npublishing #{sent + 1}: {msg!r}\n"
                if sent == 0
                else f"publishing #{sent + 1}: {msg!r}\n",
                flush=True,
            )
            publisher.publish(msg)
            sent += 1
            spin_for(node, 1.0 / args.rate if (limit is None or sent < limit) else 0.3)
    return 0
