"""recorder_node: records topics of the graph to a rosbag2 bag (MCAP, CDR), like ``ros2 bag record``.

Every ``discovery_period`` it polls the graph; each new topic that the filter selects and that has a
publisher gets a raw subscription (CDR bytes written unchanged) whose reliability/durability match the
publishers' offered QoS (transient-local latched topics such as /fly_g1/events and /cmd_vel are received
from before the recorder started); the offered profiles go into the bag. Messages are logged with their
receive time (system clock, as rosbag2) and handed to a writer thread through a bounded queue; a full
queue counts a drop. Ctrl-C / SIGTERM finish the bag; SIGKILL loses at most the chunk in progress
(``ros2 bag reindex`` finishes such a bag). An unwritable output is an error at start; a write error later
(e.g. disk full) stops the node with exit status 1 and the error in the log.
Memory: the writer keeps nothing per message or per chunk (:mod:`fly_g1_sim.bag.mcap_file`); what is
buffered is bounded by ``queue_size`` and the subscriptions' ``qos_depth``; buffers of ``mmap_threshold``
bytes or more (the chunks being written) get mappings of their own that go back to the OS when freed
(:mod:`fly_g1_sim.bag.allocator`).
Debugging memory: with the environment variable ``FLY_G1_RECORDER_TRACEMALLOC`` set to a number of frames
(e.g. 1), every stats line adds the Python heap's traced size and growth (:mod:`fly_g1_sim.bag.heap_trace`).
Which topics are recorded and what happens to their messages: :mod:`fly_g1_sim.bag.recorder`.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.subscription import Subscription

from fly_g1_sim.bag import BagError, schema
from fly_g1_sim.bag.allocator import fix_mmap_threshold
from fly_g1_sim.bag.heap_trace import heap_trace_from_env
from fly_g1_sim.bag.qos import profile_to_dict, subscription_qos
from fly_g1_sim.bag.recorder import (
    NewTopic,
    RecorderCore,
    SkippedTopic,
    TopicFilter,
    TopicSelection,
    default_output,
    parse_custom_data,
)
from fly_g1_sim.bag.writer import BagWriter, WriterOptions
from fly_g1_sim.nodes.base import declare_parameters, run_node, usage
from fly_g1_sim.rosmsg import resolve_type

NAME = "recorder_node"
PARAM_HELP = {
    "output": "bag directory to create (empty: rosbag2_<date-time>)",
    "all_topics": "record every topic (new ones too)",
    "topics": "topics to record when all_topics is false",
    "regex": "also record topics matching this regex",
    "exclude": "never record topics matching this regex",
    "include_hidden": "record hidden topics too",
    "discovery_period": "[s] graph polling period",
    "qos_depth": "[messages] subscription history depth",
    "queue_size": "[messages] writer queue bound",
    "chunk_size": "[bytes] MCAP chunk size",
    "flush_period": "[s] max age of an unwritten chunk",
    "compression": "none | zstd | lz4 (MCAP chunks)",
    "max_bag_size": "[bytes] split size (0 = never)",
    "max_bag_duration": "[s] split duration (0 = never)",
    "fsync": "fsync after each chunk",
    "custom_data": "KEY=VALUE strings for metadata.yaml",
    "stats_period": "[s] stats log period (0 = never)",
    "mmap_threshold": "[bytes] allocations this big or bigger are mmapped (glibc; 0 = allocator default)",
}


_STATUS = {"failed": False}  # set when the last node of this process closes its bag


def recordable_type(type_str: str) -> Any:
    """The message class of ``type_str`` once its schema is known (BagError / InterfaceError otherwise)."""
    cls = resolve_type(type_str)
    schema.definition(type_str)
    return cls


class RecorderNode(Node):
    """Polls the graph and subscribes (raw CDR) to each topic the :class:`TopicSelection` picks; every
    message goes to the :class:`RecorderCore` that writes the bag."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.cfg = cfg = declare_parameters(self, "recorder", NAME)
        topic_filter = TopicFilter(
            all=bool(cfg["all_topics"]),
            topics=tuple(t for t in cfg["topics"] if t),
            regex=cfg["regex"],
            exclude=cfg["exclude"],
            include_hidden=bool(cfg["include_hidden"]),
        )
        self.selection = TopicSelection(topic_filter, recordable_type)
        options = WriterOptions(
            chunk_size=int(cfg["chunk_size"]),
            flush_period=float(cfg["flush_period"]),
            compression=str(cfg["compression"]),
            max_bag_size=int(cfg["max_bag_size"]),
            max_bag_duration=float(cfg["max_bag_duration"]),
            fsync=bool(cfg["fsync"]),
        )
        self.output = cfg["output"] or default_output()
        if int(cfg["mmap_threshold"]) > 0 and not fix_mmap_threshold(int(cfg["mmap_threshold"])):
            self.get_logger().warning("mmap_threshold not applied (not glibc, or out of range)")
        writer = BagWriter(self.output, options, parse_custom_data(list(cfg["custom_data"])))
        self.core = RecorderCore(writer, int(cfg["queue_size"]))
        self.failed = False
        self._destroyed = False
        self._subs: dict[str, Subscription] = {}
        self._last_stats = time.monotonic()
        self._heap = heap_trace_from_env()
        self._discover()
        self.create_timer(float(cfg["discovery_period"]), self._discover)
        self.get_logger().info(f"recording to '{self.output}' ({options.compression} chunks)")

    def _discover(self) -> None:
        if self.core.error is not None:
            self._fail(self.core.error)
            return
        for topic, types in self.get_topic_names_and_types():
            if not self.selection.wants(topic):
                continue
            profiles = [profile_to_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
            choice = self.selection.choose(topic, types, profiles)
            if isinstance(choice, SkippedTopic):
                self.get_logger().warning(f"not recording {topic}: {choice.reason}")
            elif isinstance(choice, NewTopic):
                self._subscribe(choice)
        now = time.monotonic()
        period = float(self.cfg["stats_period"])
        if period > 0 and now - self._last_stats >= period:
            self._last_stats = now
            self.get_logger().info(self.stats_line() + self._heap.report())

    def _subscribe(self, new: NewTopic) -> None:
        """Record ``new``: a raw subscription with QoS matching its publishers, each message to the core."""
        self.core.add_topic(new.topic, new.type_str, new.profiles)
        qos = subscription_qos(new.profiles, int(self.cfg["qos_depth"]))
        self._subs[new.topic] = self.create_subscription(
            new.msg_type, new.topic, lambda data, t=new.topic: self.core.offer(t, data), qos, raw=True
        )
        self.get_logger().info(
            f"subscribed to {new.topic} ({new.type_str}, {qos.reliability.name.lower()}, "
            f"{qos.durability.name.lower()})"
        )

    def stats_line(self) -> str:
        return self.core.stats_line(len(self._subs))

    def _fail(self, exc: BagError) -> None:
        if not self.failed:
            self.failed = True
            self.get_logger().error(f"recording stopped: {exc}")
            self.context.try_shutdown()

    def destroy_node(self) -> None:
        if self._destroyed:
            return
        self._destroyed = True
        for sub in self._subs.values():
            self.destroy_subscription(sub)
        try:
            self.core.close()
        except BagError as exc:
            self.failed = True
            self.get_logger().error(f"recording failed: {exc}")
        _STATUS["failed"] = self.failed
        print(f"{NAME}: bag '{self.output}' closed: {self.stats_line()}", flush=True)
        super().destroy_node()


def spin(node: RecorderNode) -> None:
    """Spin on a single-threaded executor until Ctrl-C, SIGTERM or a recording failure."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        executor.spin()
    except ExternalShutdownException:
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)


def main(args: list[str] | None = None) -> int:
    """Run the recorder (``args``: the command line, default ``sys.argv``); exit status 1 if the bag
    could not be created or a write failed."""
    _STATUS["failed"] = False
    rc = run_node(
        NAME,
        RecorderNode,
        lambda: usage(NAME, __doc__.split("\n\n")[0], "recorder", NAME, PARAM_HELP),
        args,
        spin=spin,
    )
    return 1 if _STATUS["failed"] else rc
