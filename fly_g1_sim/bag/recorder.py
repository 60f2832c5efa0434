"""The recorder's DDS-free core: which topics to record, and a bounded queue drained by a writer thread.

Subscription callbacks call :meth:`RecorderCore.offer` (never blocks: a full queue counts a drop); the
writer thread writes each message with its receive time and cuts chunks on time (``tick``). A write error
(disk full, file removed) stops recording, is kept in ``error`` and reported by the node, never lost.
"""

from __future__ import annotations

import queue
import re
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.writer import BagWriter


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


@dataclass
class RecorderStats:
    """Counters since start: received, written, dropped (queue full) messages, bytes received, and the
    hand-over queue's high-water mark [messages] (what the recorder buffered at most: a memory bound)."""

    received: int = 0
    written: int = 0
    dropped: int = 0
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

    def _run(self) -> None:
        while True:
            try:
                item = self._queue.get(timeout=self._tick)
            except queue.Empty:
                item = ()
            if item is None:
                return
            if self.error is not None:
                continue
            try:
                with self._lock:
                    if item:
                        topic, data, t_ns = item
                        self.writer.write(topic, data, t_ns)
                        self.stats.written += 1
                        self.stats.per_topic[topic] += 1
                    self.writer.tick()
            except BagError as exc:
                self.error = exc
            except Exception as exc:  # e.g. the file closed under the writer: never a silent stop
                self.error = BagError(f"bag '{self.writer.path}': write failed: {type(exc).__name__}: {exc}")

    def close(self, timeout: float = 30.0) -> None:
        """Write what is queued, finish the bag. Raises the write error, if one happened."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(timeout)
        with self._lock:
            if not self.writer.closed:
                try:
                    self.writer.close()
                except BagError as exc:
                    self.error = self.error or exc
        if self.error is not None:
            raise self.error
