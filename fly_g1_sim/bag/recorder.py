"""The recorder's DDS-free core: which topics to record (:class:`TopicFilter`, :class:`TopicSelection`),
and a bounded queue drained by a writer thread (:class:`RecorderCore`).

A discovered topic is recorded once it has a publisher, with the type it is listed with first and the
publishers' offered QoS profiles; a type that cannot be resolved or has no schema is skipped for good.

Subscription callbacks call :meth:`RecorderCore.offer` (never blocks: a full queue counts a drop); the
writer thread writes each message with its receive time and cuts chunks on time (``tick``). A write error
(disk full, file removed) stops recording, is kept in ``error`` and reported by the node, never lost.
"""

from __future__ import annotations

import datetime
import queue
import re
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.writer import BagWriter
from fly_g1_sim.rosmsg import InterfaceError


@dataclass(frozen=True)
class TopicFilter:
    """rosbag2's topic selection: ``all`` or explicit ``topics``, ``regex`` include, ``exclude`` regex,
    hidden topics (a name part starting with ``_``) only with ``include_hidden``."""

    all: bool = True
    topics: tuple[str, ...] = ()
    regex: str = ""
    exclude: str = ""
    include_hidden: bool = False

    def __post_init__(self) -> None:
        for label, pattern in (("regex", self.regex), ("exclude", self.exclude)):
            try:
                re.compile(pattern)
            except re.error as exc:
                raise BagError(f"invalid {label} '{pattern}': {exc}") from None
        if not self.all and not self.topics and not self.regex:
            raise BagError("nothing to record: give topics, a regex, or record all topics")

    def wants(self, topic: str) -> bool:
        if self.exclude and re.search(self.exclude, topic):
            return False
        if topic in self.topics:
            return True
        if not self.include_hidden and any(part.startswith("_") for part in topic.split("/")):
            return False
        return self.all or bool(self.regex and re.search(self.regex, topic))


@dataclass(frozen=True)
class NewTopic:
    """A topic to subscribe to and record: its type string, message class and publishers' QoS profiles."""

    topic: str
    type_str: str
    msg_type: Any
    profiles: list[dict[str, Any]]


@dataclass(frozen=True)
class SkippedTopic:
    """A topic that is not recorded, and why."""

    topic: str
    reason: str


class TopicSelection:
    """Which discovered topics the recorder subscribes to.

    Args:
        topic_filter: the rosbag2 selection.
        resolve: type string -> message class; raises BagError or InterfaceError for a type that cannot be
            recorded (unknown, or no schema).
    """

    def __init__(self, topic_filter: TopicFilter, resolve: Callable[[str], Any]) -> None:
        self.filter = topic_filter
        self.resolve = resolve
        self.recorded: dict[str, str] = {}
        """topic -> type string of every topic subscribed to."""
        self.skipped: set[str] = set()

    def wants(self, topic: str) -> bool:
        """Whether ``topic`` is still to be decided (selected, neither recorded nor skipped yet)."""
        return topic not in self.recorded and topic not in self.skipped and self.filter.wants(topic)

    def choose(
        self, topic: str, types: Sequence[str], profiles: list[dict[str, Any]]
    ) -> NewTopic | SkippedTopic | None:
        """Decide a wanted topic listed with ``types`` whose publishers offer ``profiles``; None (decide
        later) while it has no publisher."""
        if not profiles:
            return None
        type_str = types[0]
        try:
            msg_type = self.resolve(type_str)
        except (BagError, InterfaceError) as exc:
            self.skipped.add(topic)
            return SkippedTopic(topic, str(exc))
        self.recorded[topic] = type_str
        return NewTopic(topic, type_str, msg_type, profiles)


def default_output() -> str:
    """rosbag2's default bag name, ``rosbag2_<local date-time>``."""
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


@dataclass
class RecorderStats:
    """Counters since start: received, written (in chunks on disk: not the chunk in progress, nor a chunk
    whose write failed), dropped (not queued: queue full, or after a write error) and lost (queued, then
    not written because a write failed: the chunk that failed and what was queued behind it) messages,
    bytes received, and the hand-over queue's high-water mark [messages] (what the recorder buffered at
    most: a memory bound). ``per_topic``: written per topic. After ``close``: received = written + dropped
    + lost."""

    received: int = 0
    written: int = 0
    dropped: int = 0
    lost: int = 0
    bytes: int = 0
    max_queued: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)


class RecorderCore:
    """Owns the bag writer and its thread. ``offer`` from any thread; ``close`` once at the end.

    Args:
        writer: an open :class:`BagWriter`.
        queue_size: [messages] bound of the hand-over queue (memory bound: queue_size x message size).
        tick_period: [s] how often the writer thread cuts a time-based chunk when idle.
    """

    def __init__(self, writer: BagWriter, queue_size: int, tick_period: float = 0.1) -> None:
        self.writer = writer
        self.stats = RecorderStats()
        self.error: BagError | None = None
        self._queue: queue.Queue[tuple[str, bytes, int] | None] = queue.Queue(maxsize=queue_size)
        self._tick = tick_period
        self._lock = threading.Lock()
        self._handed = 0  # messages taken from the queue (written + in the writer's open chunk + lost)
        self._thread = threading.Thread(target=self._run, name="bag_writer", daemon=True)
        self._thread.start()

    def add_topic(self, name: str, type_str: str, qos: list[dict[str, Any]]) -> None:
        with self._lock:
            self.writer.add_topic(name, type_str, qos)
            self.stats.per_topic.setdefault(name, 0)

    def offer(self, topic: str, data: bytes, t_ns: int | None = None) -> bool:
        """Queue one received message (receive time now unless given); False if it was dropped."""
        t_ns = time.time_ns() if t_ns is None else t_ns
        self.stats.received += 1
        self.stats.bytes += len(data)
        if self.error is not None:
            self.stats.dropped += 1
            return False
        try:
            self._queue.put_nowait((topic, data, t_ns))
        except queue.Full:
            self.stats.dropped += 1
            return False
        queued = self._queue.qsize()
        if queued > self.stats.max_queued:
            self.stats.max_queued = queued
        return True

    @property
    def queued(self) -> int:
        return self._queue.qsize()

    def stats_line(self, topics: int) -> str:
        """Counts for the log, recording ``topics`` topics."""
        s = self.stats
        line = (
            f"received {s.received}, written {s.written}, dropped {s.dropped}, queued {self.queued} "
            f"(max {s.max_queued}) on {topics} topics"
        )
        if s.lost:
            line += f"; lost {s.lost} (queued, not written: a write failed)"
        return line

    def _count(self) -> None:
        """Take the written counts from the writer (messages on disk); under ``_lock``."""
        committed = self.writer.committed_count
        if committed != self.stats.written:
            self.stats.written = committed
            for name, topic in self.writer.topics.items():
                self.stats.per_topic[name] = topic.count

    def _failed(self, error: BagError) -> None:
        """Keep the first write error; what was taken from the queue but not written is lost. Under
        ``_lock``."""
        self.error = self.error or error
        self._count()
        self.stats.lost = self._handed - self.stats.written

    def _run(self) -> None:
        while True:
            try:
                item = self._queue.get(timeout=self._tick)
            except queue.Empty:
                item = ()
            if item is None:
                return
            if self.error is not None:
                if item:
                    with self._lock:
                        self._handed += 1
                        self.stats.lost = self._handed - self.stats.written
                continue
            with self._lock:
                try:
                    if item:
                        topic, data, t_ns = item
                        self._handed += 1
                        self.writer.write(topic, data, t_ns)
                    self.writer.tick()
                    self._count()
                except BagError as exc:
                    self._failed(exc)
                except Exception as exc:  # e.g. the file closed under the writer: never a silent stop
                    self._failed(
                        BagError(f"bag '{self.writer.path}': write failed: {type(exc).__name__}: {exc}")
                    )

    def close(self, timeout: float = 30.0) -> None:
        """Write what is queued, finish the bag. Raises the write error, if one happened."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(timeout)
        with self._lock:
            if not self.writer.closed:
                try:
                    self.writer.close()
                    self._count()
                except BagError as exc:
                    self._failed(exc)
        if self.error is not None:
            raise self.error
