"""Open and validate a bag; stream its messages, also from an MCAP file its recorder never finished.

``open_bag(path)`` accepts a rosbag2 bag directory (``metadata.yaml`` + MCAP files) or a single ``.mcap``
file. Every file is read sequentially with ``mcap``'s stream reader, chunk by chunk, so a file without its
summary section (recorder killed) is read up to its last complete chunk; what follows is reported in
``FileScan.problem``. Anything that is not a readable ros2/CDR MCAP bag raises :class:`BagError` naming
the bag and the problem. Nothing is ever written by this module.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from fly_g1_sim.bag import CUSTOM_DATA_RECORD, MCAP_PROFILE, METADATA_FILE, SERIALIZATION, BagError, metadata

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class RawMessage:
    """One recorded message: topic, ``pkg/msg/Name`` type, log (receive) time [ns], CDR bytes."""

    topic: str
    type: str
    log_time_ns: int
    data: bytes


@dataclass
class FileScan:
    """What one MCAP file holds, from a full sequential read."""

    path: Path
    complete: bool = False
    """True when the file ends with its footer and magic (the recorder closed it)."""
    chunks: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    good_bytes: int = 0
    """[bytes] offset just after the last complete record."""
    problem: str = ""
    """Why reading stopped early ('' for a complete file)."""
    types: dict[str, str] = field(default_factory=dict)
    schemas: dict[str, str] = field(default_factory=dict)
    qos: dict[str, str] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    """MCAP Metadata records read (name -> string map), e.g. ``rosbag2`` and the custom data record."""

    @property
    def count(self) -> int:
        return sum(self.counts.values())

    @property
    def custom_data(self) -> dict[str, str]:
        """The bag's ``custom_data`` as this file states it ({} when it does not)."""
        if CUSTOM_DATA_RECORD in self.metadata:
            return dict(self.metadata[CUSTOM_DATA_RECORD])
        return _rosbag2_custom_data(self.metadata.get("rosbag2", {}))


def _rosbag2_custom_data(record: dict[str, str]) -> dict[str, str]:
    """``custom_data`` of a rosbag2 ``serialized_metadata`` record ({} if absent or unreadable)."""
    import yaml

    try:
        info = yaml.safe_load(record.get("serialized_metadata") or "") or {}
    except yaml.YAMLError:
        return {}
    custom = info.get("custom_data") if isinstance(info, dict) else None
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def _check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError as exc:
        raise BagError(f"cannot read '{path}': {exc.strerror or exc}") from None
    if head != MAGIC:
        what = "empty" if not head else "not an MCAP file (bad magic)"
        raise BagError(f"'{path}' is {what}")


def _records(path: Path, scan: FileScan) -> Iterator[Any]:
    """Top-level records of an MCAP file, each chunk's records inlined; stops at a truncated/corrupt tail."""
    _check_magic(path)
    with open(path, "rb") as fh:
        reader = StreamReader(fh, emit_chunks=True, record_size_limit=1 << 31)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
                    scan.chunks += 1
                    scan.good_bytes = fh.tell()
                    yield from inner
                else:
                    scan.good_bytes = fh.tell()
                    yield record
                if isinstance(record, Footer):
                    scan.complete = True
        except (EndOfFile, EOFError, struct.error):
            scan.problem = (
                f"truncated after byte {scan.good_bytes} (no MCAP footer: the recorder did not finish)"
            )
        except (McapError, ValueError, MemoryError) as exc:
            scan.problem = f"unreadable after byte {scan.good_bytes} ({type(exc).__name__}: {exc})"
        except Exception as exc:  # zstd/lz4 errors of a torn chunk
            scan.problem = f"corrupt chunk after byte {scan.good_bytes} ({type(exc).__name__}: {exc})"
    if not scan.complete and not scan.problem:
        scan.problem = "no MCAP footer (the recorder did not finish the file)"


def iter_file(path: Path, scan: FileScan | None = None) -> Iterator[RawMessage]:
    """Messages of one MCAP file in file order; fills ``scan`` (counts, schemas, problems) as it goes."""
    scan = scan if scan is not None else FileScan(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[str, str]] = {}
    for record in _records(path, scan):
        if isinstance(record, Header):
            if record.profile != MCAP_PROFILE:
                raise BagError(
                    f"'{path}': MCAP profile '{record.profile}' is not '{MCAP_PROFILE}' (foreign bag)"
                )
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            if record.message_encoding != SERIALIZATION:
                raise BagError(
                    f"'{path}': topic {record.topic} has encoding '{record.message_encoding}', not "
                    f"'{SERIALIZATION}'"
                )
            sch = schemas.get(record.schema_id)
            if sch is None:
                raise BagError(f"'{path}': topic {record.topic} has no schema (id {record.schema_id})")
            channels[record.id] = (record.topic, sch.name)
            scan.types[record.topic] = sch.name
            scan.schemas[sch.name] = sch.data.decode("utf-8", "replace")
            scan.qos[record.topic] = record.metadata.get("offered_qos_profiles", "")
            scan.counts.setdefault(record.topic, 0)
        elif isinstance(record, Metadata):
            scan.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Message):
            if record.channel_id not in channels:
                raise BagError(f"'{path}': message on unknown channel {record.channel_id}")
            topic, type_str = channels[record.channel_id]
            scan.counts[topic] += 1
            t = record.log_time
            scan.start_ns = t if scan.count == 1 else min(scan.start_ns, t)
            scan.end_ns = max(scan.end_ns, t)
            yield RawMessage(topic, type_str, t, bytes(record.data))


def file_custom_data(path: Path) -> dict[str, str]:
    """The ``custom_data`` that the MCAP file at ``path`` states, read up to its first chunk (where the
    recorder writes it) or, failing that, from the whole file (rosbag2's closing record)."""
    scan = FileScan(path)
    for record in _records(path, scan):
        if isinstance(record, Metadata) and record.name == CUSTOM_DATA_RECORD:
            return dict(record.metadata)
        if isinstance(record, Message):
            break
    return scan_file(path).custom_data


def scan_file(path: Path) -> FileScan:
    scan = FileScan(path)
    for _ in iter_file(path, scan):
        pass
    return scan


@dataclass
class Bag:
    """An opened bag: its metadata (None for a bare .mcap file) and its storage files."""

    path: Path
    info: dict[str, Any] | None
    files: list[Path]

    @property
    def custom_data(self) -> dict[str, str]:
        """metadata.yaml's ``custom_data``; for a lone .mcap file, what its Metadata records state."""
        if self.info is not None:
            return dict(self.info.get("custom_data") or {})
        return file_custom_data(self.files[0])

    def metadata_counts(self) -> dict[str, int]:
        """Per-topic message counts that metadata.yaml claims."""
        out: dict[str, int] = {}
        for item in (self.info or {}).get("topics_with_message_count", []):
            out[item["topic_metadata"]["name"]] = int(item["message_count"])
        return out

    def messages(
        self, topics: set[str] | None = None, scans: list[FileScan] | None = None
    ) -> Iterator[RawMessage]:
        """Every readable message (files in order, each in file order), optionally only ``topics``;
        each file's :class:`FileScan` (completeness, problem) is appended to ``scans`` when given."""
        for path in self.files:
            scan = FileScan(path)
            if scans is not None:
                scans.append(scan)
            for msg in iter_file(path, scan):
                if topics is None or msg.topic in topics:
                    yield msg

    def scan(self) -> list[FileScan]:
        """A full read of every file (counts, completeness, problems)."""
        return [scan_file(p) for p in self.files]


def open_bag(path: str | Path) -> Bag:
    """Open a bag directory or a single .mcap file; BagError naming it if it is not a readable bag."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag '{path}' does not exist")
    if path.is_file():
        _check_magic(path)
        return Bag(path, None, [path])
    if not (path / METADATA_FILE).is_file():
        mcaps = sorted(path.glob("*.mcap"))
        if not mcaps:
            raise BagError(f"bag '{path}': no {METADATA_FILE} and no .mcap files (not a rosbag2 bag)")
        raise BagError(f"bag '{path}': no {METADATA_FILE} (run 'ros2 bag reindex {path}' to rebuild it)")
    info = metadata.load(path)
    files = []
    for rel in info["relative_file_paths"]:
        f = path / Path(str(rel)).name
        if not f.is_file():
            raise BagError(f"bag '{path}': storage file '{rel}' listed in {METADATA_FILE} is missing")
        _check_magic(f)
        files.append(f)
    if not files:
        raise BagError(f"bag '{path}': {METADATA_FILE} lists no storage files")
    return Bag(path, info, files)
