"""What every fly_g1 node shares: parameters declared from config/<file>.yaml
(:func:`fly_g1_sim.node_config.node_defaults`), `--help`, clean shutdown, helper nodes and executors."""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from fly_g1_sim.config import config_dir
from fly_g1_sim.node_config import node_defaults
from fly_g1_sim.signals import restore_sigint


def declare_parameters(
    node: Any,
    config_name: str,
    node_name: str,
    rules: dict[str, Any] | None = None,
    descriptions: dict[str, str] | None = None,
) -> dict[str, Any]:
    """Declare every parameter of the node's config section on ``node``; return the effective values.

    With ``rules`` (name -> :class:`fly_g1_sim.param_rules.ParamRule`) the start-up values (defaults and
    ``-p`` / parameter-file overrides) are checked first (ValueError naming every bad one) and each
    parameter is declared with its descriptor (type, range, choices, read-only, ``descriptions``)."""
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    from fly_g1_sim.param_rules import start_problems

    defaults = node_defaults(config_name, node_name)
    rules, descriptions = rules or {}, descriptions or {}
    overrides = {name: p.value for name, p in getattr(node, "_parameter_overrides", {}).items()}
    problems = start_problems(rules, {name: overrides.get(name, d) for name, d in defaults.items()})
    if problems:
        raise ValueError("bad parameter: " + "; ".join(problems))
    values = {}
    for name, default in defaults.items():
        rule = rules.get(name)
        descriptor = parameter_descriptor(rule, descriptions.get(name, "")) if rule else None
        try:
            if descriptor is None:
                values[name] = node.declare_parameter(name, default).value
            else:
                values[name] = node.declare_parameter(name, default, descriptor).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ValueError(f"bad parameter {name}: {exc}") from None
    return values


def parameter_descriptor(rule: Any, description: str = "") -> Any:
    """The rcl_interfaces ParameterDescriptor of a :class:`fly_g1_sim.param_rules.ParamRule`."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

    kinds = {
        bool: ParameterType.PARAMETER_BOOL,
        int: ParameterType.PARAMETER_INTEGER,
        float: ParameterType.PARAMETER_DOUBLE,
        str: ParameterType.PARAMETER_STRING,
    }
    descriptor = ParameterDescriptor(
        name=rule.name, type=kinds[rule.kind], description=description, read_only=rule.read_only
    )
    if rule.choices:
        descriptor.additional_constraints = "one of: " + ", ".join(rule.choices)
    if rule.range is not None and rule.kind is float:
        low, high = float(rule.range.low), float(rule.range.high)
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
        if rule.low_open:
            descriptor.additional_constraints = f"> {low:g}"
    elif rule.range is not None and rule.kind is int:
        low, high = int(rule.range.low), int(rule.range.high)
        descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
    return descriptor


def add_parameter_rules(node: Any, rules: dict[str, Any], apply: Callable[[str, Any], str | None]) -> None:
    """Check every later parameter change on ``node`` by ``rules``
    (:func:`fly_g1_sim.param_rules.change_problem`: refused with the reason, read-only ones refused)
    and hand each accepted one to ``apply(name, value)``, which puts it in force or returns why it
    cannot (then refused). rclpy's own checks of the descriptors come first."""
    from rcl_interfaces.msg import SetParametersResult

    from fly_g1_sim.param_rules import change_problem

    def on_set(params: list[Any]) -> Any:
        for p in params:
            problem = change_problem(rules, p.name, p.value)
            if problem is not None:
                node.get_logger().warning(f"parameter change refused: {problem}")
                return SetParametersResult(successful=False, reason=problem)
        for p in params:
            if p.name in rules:
                problem = apply(p.name, p.value)
                if problem is not None:
                    node.get_logger().warning(f"parameter change refused: {problem}")
                    return SetParametersResult(successful=False, reason=problem)
                node.get_logger().info(f"parameter {p.name} = {p.value!r}: in force")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def usage(
    prog: str, description: str, config_name: str, node_name: str, descriptions: dict[str, str] | None = None
) -> str:
    """The text of ``--help``: what the node does and every parameter with its default."""
    descriptions = descriptions or {}
    lines = [
        f"usage: ros2 run fly_g1_sim {prog} [--ros-args [-p name:=value ...] [--params-file FILE]]",
        "",
        description.strip(),
        "",
        f"parameters (defaults from {config_dir() / (config_name + '.yaml')}):",
    ]
    for name, default in node_defaults(config_name, node_name).items():
        text = descriptions.get(name, "")
        lines.append(f"  {name:<24} {default!r:<14} {text}".rstrip())
    return "\n".join(lines)


def run_node(
    prog: str,
    factory: Callable[[], Any],
    help_text: Callable[[], str],
    argv: list[str] | None = None,
    spin: Callable[[Any], None] | None = None,
) -> int:
    """Entry point body for a node executable: `--help`, rclpy init, spin until Ctrl-C, clean shutdown."""
    restore_sigint()  # before rclpy.init, which installs its handler only over a non-ignored SIGINT
    argv = list(sys.argv if argv is None else argv)
    user_args = rclpy.utilities.remove_ros_args(argv)[1:]
    if any(a in ("-h", "--help") for a in user_args):
        print(help_text())
        return 0
    if user_args:
        sys.stderr.write(
            f"{prog}: error: unexpected arguments {user_args} (parameters go after --ros-args -p)\n"
        )
        return 2
    rclpy.init(args=argv)
    node = None
    try:
        node = factory()
        (spin or rclpy.spin)(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        if node is None:
            sys.stderr.write(f"{prog}: error: {exc}\n")
            return 1
        raise
    finally:
        stop_signal_handling()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def stop_signal_handling() -> None:
    """Uninstall rclpy's signal handlers, which joins its signal thread: call it before destroying
    executors or nodes. On SIGINT that thread triggers every executor's signal guard condition; the first
    trigger wakes the spin, and an executor shut down meanwhile frees a guard condition the thread is
    about to trigger (sim_node segfaulted so in rcl_trigger_guard_condition, about 1 stop in 50)."""
    from rclpy.signals import uninstall_signal_handlers

    uninstall_signal_handlers()


def create_helper_node(node: Any, suffix: str) -> Any:
    """A hidden node ``_<name>_<suffix>`` in ``node``'s context and namespace, for work that must not block
    ``node``'s executor (spin both with :func:`spin_with_helper`). Global ROS arguments are not applied, so a
    launch file's ``__node`` remap of the process does not rename it."""
    return rclpy.create_node(
        f"_{node.get_name()}_{suffix}",
        namespace=node.get_namespace(),
        context=node.context,
        start_parameter_services=False,
        enable_rosout=False,
        use_global_arguments=False,
    )


def spin_with_helper(node: Any, helper: Any, thread_name: str) -> None:
    """Spin ``node`` in this thread and its hidden ``helper`` node in a second thread, each on its own
    single-threaded executor (a blocking service of one never stalls the callbacks of the other; rclpy
    7.1's MultiThreadedExecutor costs ~10x more per callback, rclpy issue #1452)."""
    main, side = SingleThreadedExecutor(context=node.context), SingleThreadedExecutor(context=node.context)
    main.add_node(node)
    side.add_node(helper)

    def spin_side() -> None:
        try:
            side.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin_side, name=thread_name, daemon=True)
    thread.start()
    try:
        main.spin()
    finally:
        stop_signal_handling()  # before the executors' guard conditions are freed
        side.shutdown(timeout_sec=1.0)
        main.shutdown(timeout_sec=1.0)
        thread.join(timeout=2.0)


def matched_by(node: Any, publisher: Any, subscriber: str) -> bool:
    """Whether ``publisher`` (of ``node``) has matched a subscription of the node named ``subscriber``: that
    node is listed among the topic's subscriptions in ``node``'s graph view, and the publisher has matched at
    least as many subscriptions as the view lists. A subscription can be listed for a while (~2-3 s seen
    under load) before messages reach it; reliable volatile messages sent meanwhile are lost to it."""
    infos = node.get_subscriptions_info_by_topic(publisher.topic_name)
    listed = any(i.node_name == subscriber for i in infos)
    return listed and publisher.get_subscription_count() >= len(infos)


def create_counted_subscription(
    node: Any, msg_type: Any, topic: str, callback: Callable, qos: Any, counters: Any
):
    """``node.create_subscription(...)`` whose middleware message-lost total (messages the transport
    dropped before the node could take them) is kept in ``counters`` (an InputCounters) under ``topic``;
    without that event (an RMW that does not report it) a plain subscription."""

    def on_lost(info: Any) -> None:
        counters.lost(topic, int(info.total_count))

    try:
        events = SubscriptionEventCallbacks(message_lost=on_lost)
        return node.create_subscription(msg_type, topic, callback, qos, event_callbacks=events)
    except UnsupportedEventTypeError:
        return node.create_subscription(msg_type, topic, callback, qos)


def watch_publishers(node: Any, topic: str, period: float) -> Any:
    """A timer on ``node`` that warns, every ``period`` s at most, when the publishers of ``topic`` besides
    ``node`` change (:class:`fly_g1_sim.publisher_watch.PublisherWatch`): a second node of its kind."""
    from fly_g1_sim.publisher_watch import PublisherWatch

    watch = PublisherWatch(topic, node.get_fully_qualified_name())

    def check() -> None:
        infos = node.get_publishers_info_by_topic(topic)
        names = [(i.node_namespace.rstrip("/") + "/" + i.node_name) for i in infos]
        text = watch.update(names)
        if text is not None:
            (node.get_logger().warning if watch.others else node.get_logger().info)(text)

    return node.create_timer(period, check)


INPUT_STATS_QUEUE = 100
"""Requests ``~/input_stats`` queues (the default of 10 drops the rest of a burst of concurrent calls)."""


def create_input_stats_service(node: Any, counters: Any) -> Any:
    """``~/input_stats`` (std_srvs/srv/Trigger) on ``node``: answers ``counters.to_json()`` (the inputs
    received and rejected per input, :class:`fly_g1_sim.input_ranges` counters)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_srvs.srv import Trigger

    def answer(_req: Any, res: Any) -> Any:
        res.success, res.message = True, counters.to_json()
        return res

    queue = QoSProfile(depth=INPUT_STATS_QUEUE, reliability=ReliabilityPolicy.RELIABLE)
    return node.create_service(Trigger, "~/input_stats", answer, qos_profile=queue)
