"""A rosbag2-compatible bag writer: a directory with ``metadata.yaml`` and MCAP files (profile ``ros2``,
encoding ``cdr``, ``ros2msg`` schemas), written by :class:`fly_g1_sim.bag.mcap_file.McapFileWriter` (records
serialized by the ``mcap`` library).

Durability: messages are collected into a chunk that is written (optionally zstd/lz4-compressed) and
fsynced when it reaches ``chunk_size`` bytes or is ``flush_period`` seconds old; ``metadata.yaml`` is then
rewritten atomically with the counts of everything on disk. A writer killed with SIGKILL therefore loses
at most the chunk in progress, and the bag's metadata matches its complete chunks
(:mod:`fly_g1_sim.bag.recover` adds the missing MCAP summary). Write errors (disk full, permissions) raise
:class:`BagError` naming the bag, at open or at the write that failed.
Splitting: a new file ``<bag>_<i>.mcap`` starts when the current one exceeds ``max_bag_size`` bytes or
``max_bag_duration`` seconds of log time (0 = never), as ``ros2 bag record -b/-d`` do.
Custom data: every MCAP file starts with a Metadata record ``fly_g1_custom_data`` holding ``custom_data``
(also in metadata.yaml), so a lone or truncated file still names its controller.
Memory: bounded over any recording length. Per message, nothing outlives its chunk; the MCAP chunk indexes
wait on disk (an anonymous spill file) for the summary; what stays is O(topics + files).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fly_g1_sim.bag import (
    CUSTOM_DATA_RECORD,
    MCAP_PROFILE,
    SCHEMA_ENCODING,
    SERIALIZATION,
    BagError,
    metadata,
    schema,
)
from fly_g1_sim.bag.mcap_file import McapFileWriter
from fly_g1_sim.bag.metadata import FileInfo, TopicInfo
from fly_g1_sim.bag.qos import normalize, profiles_yaml

COMPRESSION = ("none", "zstd", "lz4")


@dataclass(frozen=True)
class WriterOptions:
    """How a bag is written (defaults in config/recorder.yaml)."""

    chunk_size: int = 1 << 20
    """[bytes] uncompressed chunk size that triggers a chunk write."""
    flush_period: float = 1.0
    """[s] wall time after which a non-empty chunk is written anyway (bounds loss on SIGKILL)."""
    compression: str = "none"
    """Chunk compression: none | zstd | lz4."""
    max_bag_size: int = 0
    """[bytes] split to a new file beyond this size (0 = never)."""
    max_bag_duration: float = 0.0
    """[s] split to a new file beyond this much log time (0 = never)."""
    fsync: bool = True
    """fsync the file after each chunk (survives power loss, not only SIGKILL)."""

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSION:
            raise BagError(f"unknown compression '{self.compression}' (use {' | '.join(COMPRESSION)})")
        if self.chunk_size <= 0 or self.flush_period <= 0:
            raise BagError("chunk_size and flush_period must be positive")
        if self.max_bag_size < 0 or self.max_bag_duration < 0:
            raise BagError("max_bag_size and max_bag_duration must be >= 0")


class BagWriter:
    """Write one bag. ``add_topic`` before the first ``write`` on a topic; ``close`` finishes it.

    Args:
        path: bag directory to create (must not exist, its parent must be writable).
        options: chunking, compression, splitting.
        custom_data: string map stored in metadata.yaml ``custom_data`` (e.g. the controller).
    """

    def __init__(
        self,
        path: str | Path,
        options: WriterOptions | None = None,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.options = options or WriterOptions()
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.topics: dict[str, TopicInfo] = {}
        self.files: list[FileInfo] = []
        self._pending: dict[str, int] = {}
        self._pending_file = FileInfo("")
        self._pending_bytes = 0
        self._last_flush = time.monotonic()
        self._writer: McapFileWriter | None = None
        self._stream = None
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.closed = False
        if self.path.exists():
            raise BagError(f"bag '{self.path}': output folder already exists")
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise BagError(
                f"bag '{self.path}': cannot create the bag folder: {exc.strerror or exc}"
            ) from None
        self._open_file()
        self._write_metadata()

    # ------------------------------------------------------------------ files
    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self.files)}.mcap"
        try:
            self._stream = open(self.path / name, "xb")
            # chunks are cut here (flush), so the counts on disk are known
            self._writer = McapFileWriter(
                self._stream,
                self.options.compression,
                spill_dir=self.path,
                profile=MCAP_PROFILE,
                library="fly_g1 recorder",
            )
            self._writer.add_metadata(CUSTOM_DATA_RECORD, self.custom_data)
        except OSError as exc:
            raise BagError(f"bag '{self.path}': cannot write {name}: {exc.strerror or exc}") from None
        self.files.append(FileInfo(name))
        self._channels.clear()
        self._schemas.clear()
        for topic in self.topics.values():
            self._register(topic)
        self._flush_stream()

    def _register(self, topic: TopicInfo) -> None:
        assert self._writer is not None
        if topic.type not in self._schemas:
            text = schema.definition(topic.type)
            self._schemas[topic.type] = self._writer.register_schema(
                topic.type, SCHEMA_ENCODING, text.encode("utf-8")
            )
        self._channels[topic.name] = self._writer.register_channel(
            topic.name,
            SERIALIZATION,
            self._schemas[topic.type],
            {"offered_qos_profiles": profiles_yaml(topic.qos), "topic_type_hash": ""},
        )

    def _close_file(self) -> None:
        if self._writer is None:
            return
        self._flush_chunk()
        try:
            self._writer.add_metadata(
                "rosbag2",
                {"serialized_metadata": metadata.dump(self._metadata()["rosbag2_bagfile_information"])},
            )
            self._writer.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
            self._stream.close()
        except (OSError, ValueError) as exc:
            reason = getattr(exc, "strerror", None) or exc
            raise BagError(f"bag '{self.path}': cannot finish {self.files[-1].path}: {reason}") from None
        self._writer = None

    # ------------------------------------------------------------------ topics and messages
    def add_topic(self, name: str, type_str: str, qos: list[dict[str, Any]] | None = None) -> None:
        """Declare a topic (``pkg/msg/Name``) with the QoS profiles its publishers offer."""
        if name in self.topics:
            return
        if len(type_str.split("/")) == 2:
            pkg, msg = type_str.split("/")
            type_str = f"{pkg}/msg/{msg}"
        schema.definition(type_str)  # BagError now if the type is unknown
        topic = TopicInfo(name, type_str, [normalize(p) for p in qos or []])
        self.topics[name] = topic
        self._pending[name] = 0
        self._register(topic)

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Add one CDR message (bytes exactly as received) logged at ``log_time_ns``."""
        if self.closed:
            raise BagError(f"bag '{self.path}': write after close")
        if topic not in self._channels:
            raise BagError(f"bag '{self.path}': topic '{topic}' was not added before writing")
        self._maybe_split(log_time_ns)
        assert self._writer is not None
        self._writer.add_message(self._channels[topic], log_time_ns, data, log_time_ns)
        self._pending[topic] += 1
        self._pending_file.add(log_time_ns)
        self._pending_bytes += len(data) + 31
        if self._pending_bytes >= self.options.chunk_size:
            self._flush_chunk()

    def tick(self) -> None:
        """Write the chunk in progress if it is older than ``flush_period`` (call this periodically)."""
        if self._pending_file.count and time.monotonic() - self._last_flush >= self.options.flush_period:
            self._flush_chunk()

    def _maybe_split(self, t_ns: int) -> None:
        cur = self.files[-1]
        opts = self.options
        if cur.count == 0 and self._pending_file.count == 0:
            return
        size = self._stream.tell() + self._pending_bytes
        start = cur.start_ns if cur.count else self._pending_file.start_ns
        if (opts.max_bag_size and size >= opts.max_bag_size) or (
            opts.max_bag_duration and t_ns - start >= opts.max_bag_duration * 1e9
        ):
            self._close_file()
            self._open_file()
            self._write_metadata()

    def _flush_chunk(self) -> None:
        self._last_flush = time.monotonic()
        if self._pending_file.count == 0:
            return
        self._flush_stream()
        cur, pend = self.files[-1], self._pending_file
        if cur.count == 0:
            cur.start_ns, cur.end_ns = pend.start_ns, pend.end_ns
        cur.start_ns, cur.end_ns = min(cur.start_ns, pend.start_ns), max(cur.end_ns, pend.end_ns)
        cur.count += pend.count
        for name, n in self._pending.items():
            self.topics[name].count += n
            self._pending[name] = 0
        self._pending_file = FileInfo("")
        self._pending_bytes = 0
        self._write_metadata()

    def _flush_stream(self) -> None:
        assert self._writer is not None
        try:
            self._writer.flush()
            if self.options.fsync:
                os.fsync(self._stream.fileno())
        except (OSError, ValueError) as exc:
            reason = getattr(exc, "strerror", None) or exc
            raise BagError(f"bag '{self.path}': writing {self.files[-1].path} failed: {reason}") from None

    def _metadata(self) -> dict[str, Any]:
        return metadata.build(self.topics, self.files, self.custom_data)

    def _write_metadata(self) -> None:
        metadata.write(self.path, self._metadata())

    # ------------------------------------------------------------------ stats and close
    @property
    def message_count(self) -> int:
        """Messages written so far, including the chunk in progress."""
        return sum(f.count for f in self.files) + self._pending_file.count

    @property
    def committed_count(self) -> int:
        """Messages in chunks written to disk (what metadata.yaml counts); not the chunk in progress,
        nor a chunk whose write failed."""
        return sum(f.count for f in self.files)

    @property
    def bytes_written(self) -> int:
        """[bytes] on disk in every file, plus the chunk in progress (uncompressed estimate)."""
        done = sum((self.path / f.path).stat().st_size for f in self.files[:-1])
        return done + (self._stream.tell() if self._stream and not self._stream.closed else 0)

    def close(self) -> None:
        """Write the last chunk, the MCAP summary and the final metadata.yaml. Idempotent."""
        if self.closed:
            return
        self.closed = True
        self._close_file()
        self._write_metadata()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
