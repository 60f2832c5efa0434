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
(e.g. 1), the Python heap is traced and every stats line adds its traced size and the allocation sites that
grew most since the first stats line (tracemalloc: Python allocations only, not DDS or allocator overhead).
"""

from __future__ import annotations

import datetime
import os
import time
import tracemalloc

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.allocator import fix_mmap_threshold
from fly_g1_sim.nodes.base import declare_parameters, run_node, usage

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
TRACEMALLOC_ENV = "FLY_G1_RECORDER_TRACEMALLOC"
HEAP_TOP = 3
"""Allocation sites listed per stats line when the heap is traced."""


class HeapTrace:
    """Python heap growth since the first report (tracemalloc), for the stats line; inactive if frames <= 0.

    Args:
        frames: traceback depth per allocation (0 = do not trace).
    """

    def __init__(self, frames: int) -> None:
        self.active = frames > 0
        self._base: tracemalloc.Snapshot | None = None
        if self.active and not tracemalloc.is_tracing():
            tracemalloc.start(frames)

    def report(self) -> str:
        """``python heap X MiB traced, grown: site +KiB, ...`` ('' when inactive)."""
        if not self.active:
            return ""
        snap = tracemalloc.take_snapshot().filter_traces([tracemalloc.Filter(False, tracemalloc.__file__)])
        self._base = self._base or snap
        top = snap.compare_to(self._base, "lineno")[:HEAP_TOP]
        sites = ", ".join(
            f"{os.path.basename(frame.filename)}:{frame.lineno} {st.size_diff / 1024:+.0f} KiB"
            for st in top
            for frame in [st.traceback[0]]
        )
        return f"; python heap {tracemalloc.get_traced_memory()[0] / 2**20:.2f} MiB traced, grown: {sites}"


def default_output() -> str:
    return datetime.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def parse_custom_data(items: list[str]) -> dict[str, str]:
    """``["k=v", ...]`` -> ``{k: v}`` (empty strings ignored); BagError for an item without '='."""
    out = {}
    for item in items:
        if not item:
            continue
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise BagError(f"custom_data item '{item}' is not KEY=VALUE")
        out[key] = value
    return out


def make_node():
    from rclpy.node import Node

    from fly_g1_sim.bag import schema
    from fly_g1_sim.bag.qos import profile_to_dict, subscription_qos
    from fly_g1_sim.bag.recorder import RecorderCore, TopicFilter
    from fly_g1_sim.bag.writer import BagWriter, WriterOptions
    from fly_g1_sim.rosmsg import InterfaceError, resolve_type

    class RecorderNode(Node):
        def __init__(self) -> None:
            super().__init__(NAME)
            self.cfg = cfg = declare_parameters(self, "recorder", NAME)
            self.filter = TopicFilter(
                all=bool(cfg["all_topics"]),
                topics=tuple(t for t in cfg["topics"] if t),
                regex=cfg["regex"],
                exclude=cfg["exclude"],
                include_hidden=bool(cfg["include_hidden"]),
            )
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
            self._subs: dict[str, object] = {}
            self._skipped: set[str] = set()
            self._schema, self._profile_to_dict, self._sub_qos = schema, profile_to_dict, subscription_qos
            self._resolve, self._interface_error = resolve_type, InterfaceError
            self._last_stats = time.monotonic()
            self._heap = HeapTrace(int(os.environ.get(TRACEMALLOC_ENV, "0") or 0))
            self._discover()
            self.create_timer(float(cfg["discovery_period"]), self._discover)
            self.get_logger().info(f"recording to '{self.output}' ({options.compression} chunks)")

        def _discover(self) -> None:
            if self.core.error is not None:
                self._fail(self.core.error)
                return
            for topic, types in self.get_topic_names_and_types():
                if topic in self._subs or topic in self._skipped or not self.filter.wants(topic):
                    continue
                infos = self.get_publishers_info_by_topic(topic)
                if not infos:
                    continue  # only subscribers so far: nothing to record yet
                type_str = types[0]
                try:
                    cls = self._resolve(type_str)
                    self._schema.definition(type_str)
                except (BagError, self._interface_error) as exc:
                    self._skipped.add(topic)
                    self.get_logger().warning(f"not recording {topic}: {exc}")
                    continue
                profiles = [self._profile_to_dict(i.qos_profile) for i in infos]
                self.core.add_topic(topic, type_str, profiles)
                qos = self._sub_qos(profiles, int(self.cfg["qos_depth"]))
                self._subs[topic] = self.create_subscription(
                    cls, topic, lambda data, t=topic: self.core.offer(t, data), qos, raw=True
                )
                self.get_logger().info(
                    f"subscribed to {topic} ({type_str}, {qos.reliability.name.lower()}, "
                    f"{qos.durability.name.lower()})"
                )
            now = time.monotonic()
            period = float(self.cfg["stats_period"])
            if period > 0 and now - self._last_stats >= period:
                self._last_stats = now
                self.get_logger().info(self.stats_line() + self._heap.report())

        def stats_line(self) -> str:
            s = self.core.stats
            return (
                f"received {s.received}, written {s.written}, dropped {s.dropped}, queued {self.core.queued} "
                f"(max {s.max_queued}) on {len(self._subs)} topics"
            )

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

    return RecorderNode()


def spin(node) -> None:
    """Spin on a single-threaded executor until Ctrl-C, SIGTERM or a recording failure."""
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        executor.spin()
    except ExternalShutdownException:
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)


def main(argv: list[str] | None = None) -> int:
    """Run the recorder; exit status 1 if the bag could not be created or a write failed."""
    _STATUS["failed"] = False
    rc = run_node(
        NAME,
        make_node,
        lambda: usage(NAME, __doc__.split("\n\n")[0], "recorder", NAME, PARAM_HELP),
        argv,
        spin=spin,
    )
    return 1 if _STATUS["failed"] else rc
