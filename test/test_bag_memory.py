"""Bounded memory of the bag writer over a long recording (issue #6): the MCAP file writer produces the same
bytes as the ``mcap`` library's Writer, but its Python heap does not grow with the number of chunks or
messages written (the library keeps a ChunkIndex object per chunk, ~1.4 KiB with 15 channels)."""

from __future__ import annotations

import gc
import io
import os
import tracemalloc
from pathlib import Path

import pytest

from fly_g1_sim.bag.mcap_file import McapFileWriter
from fly_g1_sim.bag.writer import BagWriter, WriterOptions

CHANNELS = 15


def feed(writer, channels: list[int], n_chunks: int, per_chunk: int, t_ns: int) -> int:
    """Write ``n_chunks`` chunks of ``per_chunk`` 200-byte messages round-robin; returns the last log time."""
    data = b"x" * 200
    for _ in range(n_chunks):
        for k in range(per_chunk):
            t_ns += 1000
            writer.add_message(channels[k % len(channels)], t_ns, data, t_ns)
        writer.flush()
    return t_ns


def traced_bytes() -> int:
    gc.collect()
    return tracemalloc.get_traced_memory()[0]


@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_same_bytes_as_the_mcap_library_writer(tmp_path, compression):
    from mcap.writer import CompressionType, Writer

    kinds = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
    ours, theirs = io.BytesIO(), io.BytesIO()
    lib = Writer(theirs, chunk_size=1 << 62, compression=kinds[compression])
    lib.start(profile="ros2", library="test")
    for w in (McapFileWriter(ours, compression, tmp_path, profile="ros2", library="test"), lib):
        schema = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        a = w.register_channel("/a", "cdr", schema, {"offered_qos_profiles": ""})
        b = w.register_channel("/b", "cdr", schema, {})
        w.flush()  # no messages yet: no chunk
        t = feed(w, [b, a, b], 4, 50, 10**18)
        c = w.register_channel("/c", "cdr", schema, {})  # a topic that appears later
        w.add_message(c, t + 5, b"late", t + 5)
        w.flush()
        w.add_metadata("rosbag2", {"serialized_metadata": "version: 9"})
        w.finish()
    assert ours.getvalue() == theirs.getvalue()


def test_file_writer_heap_does_not_grow_with_chunks(tmp_path):
    """2,000 chunks (~8 min of recording at 4 chunks/s): the heap stays flat, the summary indexes them all."""
    from mcap.reader import make_reader

    path = tmp_path / "long.mcap"
    with open(path, "wb") as fh:
        w = McapFileWriter(fh, "none", tmp_path, profile="ros2")
        schema = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        channels = [w.register_channel(f"/t{i}", "cdr", schema, {}) for i in range(CHANNELS)]
        tracemalloc.start()
        try:
            t = feed(w, channels, 200, 30, 10**18)
            before = traced_bytes()
            feed(w, channels, 1800, 30, t)
            grown = traced_bytes() - before
        finally:
            tracemalloc.stop()
        assert w.spilled_bytes == 2000 * (73 + 10 * CHANNELS)  # the chunk indexes wait on disk
        w.finish()
    assert grown < 16 * 1024, f"{grown} bytes more after 1,800 chunks ({grown / 1800:.0f} B/chunk)"
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) == summary.statistics.chunk_count == 2000
        assert summary.statistics.message_count == 60_000
        assert sum(1 for _ in reader.iter_messages(topics=["/t3"])) == 4000  # through the message indexes


def test_bag_writer_heap_does_not_grow_with_messages(tmp_path):
    """The whole bag writer (counts, metadata.yaml per chunk): flat over 200 more chunks of messages."""
    w = BagWriter(tmp_path / "bag", WriterOptions(chunk_size=4096, fsync=False))
    topics = [f"/t{i}" for i in range(CHANNELS)]
    for name in topics:
        w.add_topic(name, "std_msgs/msg/String")
    data, t, k = b"x" * 200, 10**18, 0
    tracemalloc.start()
    try:
        before = None
        while w._writer.chunk_count < 240:
            t, k = t + 1000, k + 1
            w.write(topics[k % CHANNELS], data, t)
            if before is None and w._writer.chunk_count == 40:
                before = traced_bytes()
        grown = traced_bytes() - before
    finally:
        tracemalloc.stop()
    # the chunk index spill file is anonymous: nothing else in the bag folder
    assert sorted(os.listdir(tmp_path / "bag")) == ["bag_0.mcap", "metadata.yaml"]
    w.close()
    assert grown < 16 * 1024, f"{grown} bytes more after 200 chunks ({k} messages)"
    assert sorted(os.listdir(tmp_path / "bag")) == ["bag_0.mcap", "metadata.yaml"]
    assert Path(tmp_path / "bag" / "bag_0.mcap").stat().st_size > 200 * 4096


def test_recorder_core_reports_its_queue_high_water_mark(tmp_path):
    """The hand-over queue's high-water mark (what the recorder buffered at most) is kept in the stats."""
    from fly_g1_sim.bag.recorder import RecorderCore

    core = RecorderCore(BagWriter(tmp_path / "bag", WriterOptions(fsync=False)), queue_size=1000)
    core.add_topic("/t", "std_msgs/msg/String", [])
    for i in range(200):
        core.offer("/t", b"\x00\x01\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00", 10**9 + i)
    core.close()
    assert core.stats.written == 200 and 1 <= core.stats.max_queued <= 200


def test_heap_trace_reports_only_when_asked():
    import tracemalloc

    from fly_g1_sim.bag.heap_trace import HeapTrace

    assert HeapTrace(0).report() == ""
    trace = HeapTrace(1)
    try:
        first, second = trace.report(), trace.report()
    finally:
        tracemalloc.stop()
    assert first.startswith("; python heap ") and "MiB traced, grown:" in second


FRAGMENTING = """
import sys
from fly_g1_sim.bag.allocator import fix_mmap_threshold

def rss_kib():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmRSS:"))

if sys.argv[1] == "fixed":
    assert fix_mmap_threshold(128 * 1024)
first = bytearray(1 << 20)
del first  # glibc's dynamic threshold now rises above 1 MiB: later chunk-sized buffers come from the heap
buffers, keep = [], []
for _ in range(64):  # 64 chunk-sized buffers, each followed by a small long-lived block
    buffers.append(bytearray(1 << 20))
    keep.append(bytearray(4096))
before = rss_kib()
del buffers
print(before - rss_kib())
"""


@pytest.mark.skipif(
    not Path("/proc/self/status").exists() or os.confstr("CS_GNU_LIBC_VERSION") is None,
    reason="needs Linux with glibc",
)
def test_fixed_mmap_threshold_returns_freed_chunk_buffers():
    """Side by side in fresh processes: 64 freed 1 MiB buffers between live blocks stay resident with glibc's
    dynamic threshold and go back to the OS with the recorder's fixed one."""
    import subprocess
    import sys

    def released_mib(mode: str) -> float:
        out = subprocess.run(
            [sys.executable, "-c", FRAGMENTING, mode], capture_output=True, text=True, check=True,
            env=dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1])),
        )  # fmt: skip
        return int(out.stdout.strip()) / 1024

    default, fixed = released_mib("default"), released_mib("fixed")
    assert fixed > 56, f"fixed threshold: only {fixed:.1f} of 64 MiB went back to the OS"
    assert default < 8, f"default threshold released {default:.1f} MiB: the test no longer fragments"


def test_fix_mmap_threshold_refuses_nonpositive_sizes():
    from fly_g1_sim.bag.allocator import fix_mmap_threshold

    assert fix_mmap_threshold(0) is False and fix_mmap_threshold(-5) is False
