"""One MCAP file written chunk by chunk in bounded memory (the records are serialized by ``mcap.records``).

``mcap.writer.Writer`` keeps a ``ChunkIndex`` object (with a dict of per-channel message index offsets) in
memory for every chunk until ``finish`` writes the summary: about 1.4 KiB of Python heap per chunk with 15
channels, i.e. ~20 MiB per hour at the recorder's ~4 chunks/s. This writer serializes each chunk index as
soon as its chunk is on disk (73 + 10 x channels bytes) and appends it to an anonymous spill file in the
bag folder, copied into the summary section at ``finish``. What stays in memory is O(schemas + channels +
metadata records) plus the chunk in progress (its bytes and, per message, one (log time, offset) index
pair, released when the chunk is written): nothing grows with the number of chunks or messages written.

File layout (as ``mcap.writer.Writer`` with its defaults): magic, Header, chunks (schemas and channels
inside the chunk where they were registered), each followed by its MessageIndex records, Metadata records,
DataEnd, then the summary: repeated schemas and channels, Statistics, ChunkIndex records, MetadataIndex
records, SummaryOffset records, Footer (summary CRC), magic. The data section CRC is not computed (0).
"""

from __future__ import annotations

import struct
import tempfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
COPY_BLOCK = 1 << 16
"""[bytes] block size when the spilled chunk indexes are copied into the summary."""


def _compressor(name: str) -> Callable[[bytes], bytes] | None:
    """The chunk compression function for ``none`` | ``zstd`` | ``lz4`` (None = stored uncompressed)."""
    if name == "none":
        return None
    if name == "zstd":
        import zstandard

        return zstandard.ZstdCompressor().compress
    if name == "lz4":
        import lz4.frame

        return lz4.frame.compress
    raise ValueError(f"unknown compression '{name}'")


def _record_bytes(record: Any) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class McapFileWriter:
    """Write one MCAP file to ``stream``: ``register_schema`` / ``register_channel``, ``add_message``,
    ``flush`` (cuts the chunk in progress), ``add_metadata``, ``finish`` (summary + footer; the stream
    stays open).

    Args:
        stream: binary file open for writing, positioned at its start.
        compression: chunk compression, ``none`` | ``zstd`` | ``lz4``.
        spill_dir: folder for the anonymous (already unlinked) file holding the chunk indexes.
        profile: MCAP header profile (``ros2``).
        library: MCAP header library string.
    """

    def __init__(
        self,
        stream: IO[bytes],
        compression: str,
        spill_dir: str | Path,
        profile: str = "",
        library: str = "",
    ) -> None:
        self._stream = stream
        self._compression = "" if compression == "none" else compression
        self._compress = _compressor(compression)
        self._spill = tempfile.TemporaryFile(dir=spill_dir, prefix=".chunk_index_")
        self._spill_bytes = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._channel_counts: dict[int, int] = {}  # channel id -> messages, in order of first message
        self._message_count = 0
        self._chunk_count = 0
        self._start_ns = 0
        self._end_ns = 0
        self._chunk = RecordBuilder()
        self._chunk_index: dict[int, list[tuple[int, int]]] = {}
        self._chunk_messages = 0
        self._chunk_start_ns = 0
        self._chunk_end_ns = 0
        self.finished = False
        self._write(MAGIC + _record_bytes(Header(profile, library)))

    # ------------------------------------------------------------------ state
    @property
    def chunk_bytes(self) -> int:
        """[bytes] uncompressed size of the chunk in progress."""
        return self._chunk.count

    @property
    def chunk_count(self) -> int:
        """Chunks written to the file so far."""
        return self._chunk_count

    @property
    def spilled_bytes(self) -> int:
        """[bytes] serialized chunk indexes waiting in the spill file for the summary."""
        return self._spill_bytes

    def _write(self, data: bytes) -> None:
        self._stream.write(data)

    # ------------------------------------------------------------------ records
    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema (written into the chunk in progress and the summary); returns its id (1, 2, ...)."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        schema.write(self._chunk)
        return schema.id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, meta: dict[str, str]
    ) -> int:
        """Add a channel (written into the chunk in progress and the summary); returns its id (1, 2, ...)."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(meta),
        )
        self._channels.append(channel)
        channel.write(self._chunk)
        return channel.id

    def add_message(self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int) -> None:
        """Append one message to the chunk in progress (sequence 0, as rosbag2)."""
        if self._chunk_messages == 0:
            self._chunk_start_ns = self._chunk_end_ns = log_time_ns
        else:
            self._chunk_start_ns = min(self._chunk_start_ns, log_time_ns)
            self._chunk_end_ns = max(self._chunk_end_ns, log_time_ns)
        index = self._chunk_index.get(channel_id)
        if index is None:
            index = self._chunk_index[channel_id] = []
        index.append((log_time_ns, self._chunk.count))
        Message(
            channel_id=channel_id,
            log_time=log_time_ns,
            data=data,
            publish_time=publish_time_ns,
            sequence=0,
        ).write(self._chunk)
        self._chunk_messages += 1
        self._channel_counts[channel_id] = self._channel_counts.get(channel_id, 0) + 1

    def flush(self) -> None:
        """Write the chunk in progress (if it has messages) and its message indexes; flush the stream.
        Its chunk index goes to the spill file; the chunk's message index pairs are released."""
        if self._chunk_messages:
            self._write_chunk()
        self._stream.flush()

    def _write_chunk(self) -> None:
        raw = self._chunk.end()
        data = self._compress(raw) if self._compress else raw
        chunk_start = self._stream.tell()
        record = _record_bytes(
            Chunk(
                compression=self._compression,
                data=data,
                message_start_time=self._chunk_start_ns,
                message_end_time=self._chunk_end_ns,
                uncompressed_crc=zlib.crc32(raw),
                uncompressed_size=len(raw),
            )
        )
        uncompressed_size, compressed_size = len(raw), len(data)
        del raw, data
        self._write(record)
        chunk_length = len(record)
        del record
        offsets: dict[int, int] = {}
        indexes = RecordBuilder()
        base = chunk_start + chunk_length
        for channel_id in self._chunk_index:  # order of first message in the chunk, as mcap's Writer
            offsets[channel_id] = base + indexes.count
            MessageIndex(channel_id=channel_id, records=self._chunk_index[channel_id]).write(indexes)
        index_bytes = indexes.end()
        self._write(index_bytes)
        entry = _record_bytes(
            ChunkIndex(
                message_start_time=self._chunk_start_ns,
                message_end_time=self._chunk_end_ns,
                chunk_start_offset=chunk_start,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=len(index_bytes),
                compression=self._compression,
                compressed_size=compressed_size,
                uncompressed_size=uncompressed_size,
            )
        )
        self._spill.write(entry)
        self._spill_bytes += len(entry)
        if self._message_count == 0:
            self._start_ns, self._end_ns = self._chunk_start_ns, self._chunk_end_ns
        self._start_ns = min(self._start_ns, self._chunk_start_ns)
        self._end_ns = max(self._end_ns, self._chunk_end_ns)
        self._message_count += self._chunk_messages
        self._chunk_count += 1
        self._chunk_index = {}
        self._chunk_messages = 0

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a Metadata record (after cutting the chunk in progress); it is indexed in the summary."""
        self.flush()
        offset = self._stream.tell()
        record = _record_bytes(Metadata(name=name, metadata=dict(data)))
        self._write(record)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record), name=name))

    # ------------------------------------------------------------------ summary
    def finish(self) -> None:
        """Write the last chunk, DataEnd, the summary section, the footer and the closing magic; close the
        spill file. The stream is flushed, not closed. Idempotent."""
        if self.finished:
            return
        self.flush()
        self._write(_record_bytes(DataEnd(data_section_crc=0)))
        summary_start = self._stream.tell()
        crc = 0
        groups: list[SummaryOffset] = []
        position = summary_start

        def emit(data: bytes) -> None:
            nonlocal crc, position
            self._write(data)
            crc = zlib.crc32(data, crc)
            position += len(data)

        def group(opcode: Opcode, records: list[Any]) -> None:
            start = position
            for rec in records:
                emit(_record_bytes(rec))
            groups.append(
                SummaryOffset(group_opcode=opcode, group_start=start, group_length=position - start)
            )

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        group(Opcode.STATISTICS, [self._statistics()])
        start = position
        self._spill.flush()
        self._spill.seek(0)
        while block := self._spill.read(COPY_BLOCK):
            emit(block)
        self._spill.close()
        groups.append(
            SummaryOffset(group_opcode=Opcode.CHUNK_INDEX, group_start=start, group_length=position - start)
        )
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offsets_start = position
        for rec in groups:
            emit(_record_bytes(rec))
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start), crc)
        footer = Footer(summary_start=summary_start, summary_offset_start=offsets_start, summary_crc=crc)
        self._write(_record_bytes(footer) + MAGIC)
        self._stream.flush()
        self.finished = True

    def _statistics(self) -> Statistics:
        return Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=dict(self._channel_counts),
            chunk_count=self._chunk_count,
            message_count=self._message_count,
            message_end_time=self._end_ns,
            message_start_time=self._start_ns,
            metadata_count=len(self._metadata_indexes),
            schema_count=len(self._schemas),
        )
