"""The bag writer (pure, no DDS): rosbag2 layout, round trip through rosbags AnyReader and the mcap reader,
metadata counts, zstd chunks, splitting, durability of a killed writer, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.reader import open_bag, scan_file
from fly_g1_sim.bag.writer import BagWriter, WriterOptions

QOS = [{"reliability": "reliable", "durability": "transient_local", "history": "keep_last", "depth": 1}]


def joint_state_bytes(i: int) -> bytes:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    msg = JointState(name=["a", "b"], position=[float(i), -1.5], velocity=[0.0, 0.0], effort=[0.0, 0.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 20_000_000, 1_000_000_000)
    return serialize_message(msg)


def event_bytes(kind: int) -> bytes:
    from fly_g1_msgs.msg import EpisodeEvent
    from rclpy.serialization import serialize_message

    return serialize_message(EpisodeEvent(kind=kind, reason="height", terrain="flat", speed=0.5, step=7))


def write_bag(path: Path, n: int, options: WriterOptions | None = None) -> list[bytes]:
    payloads = [joint_state_bytes(i) for i in range(n)]
    with BagWriter(path, options or WriterOptions(chunk_size=4096), {"controller": "t_graph"}) as w:
        w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        w.add_topic("/fly_g1/events", "fly_g1_msgs/msg/EpisodeEvent", QOS)
        w.write("/fly_g1/events", event_bytes(0), 10**9)
        for i, data in enumerate(payloads):
            w.write("/joint_states", data, 10**9 + i * 20_000_000)
    return payloads


def anyreader_messages(path: Path) -> dict[str, list]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[str, list] = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((raw, reader.deserialize(raw, conn.msgtype)))
    return out


def test_round_trip_with_anyreader_keeps_bytes_and_custom_type(tmp_path):
    payloads = write_bag(tmp_path / "bag", 200)
    got = anyreader_messages(tmp_path / "bag")
    assert [bytes(raw) for raw, _ in got["/joint_states"]] == payloads
    assert got["/joint_states"][42][1].position[0] == 42.0
    event = got["/fly_g1/events"][0][1]
    assert (event.kind, event.reason, event.step) == (0, "height", 7)


def test_mcap_library_reads_summary_and_ros2_schemas(tmp_path):
    from mcap.reader import make_reader

    write_bag(tmp_path / "bag", 50)
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas["fly_g1_msgs/msg/EpisodeEvent"].encoding == "ros2msg"
        assert b"MSG: std_msgs/Header" in schemas["fly_g1_msgs/msg/EpisodeEvent"].data
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert summary.statistics.message_count == 51
        assert sum(1 for _ in reader.iter_messages()) == 51


def test_metadata_counts_match_the_file(tmp_path):
    write_bag(tmp_path / "bag", 120)
    bag = open_bag(tmp_path / "bag")
    scan = scan_file(bag.files[0])
    assert bag.metadata_counts() == scan.counts == {"/joint_states": 120, "/fly_g1/events": 1}
    assert bag.info["message_count"] == 121
    assert bag.info["files"][0]["message_count"] == 121
    assert bag.custom_data == {"controller": "t_graph"}
    assert bag.info["duration"]["nanoseconds"] == 119 * 20_000_000


def test_zstd_chunks_are_compressed_and_readable(tmp_path):
    from mcap.reader import make_reader

    write_bag(tmp_path / "plain", 500, WriterOptions(compression="none"))
    payloads = write_bag(tmp_path / "zstd", 500, WriterOptions(compression="zstd"))
    with open(tmp_path / "zstd" / "zstd_0.mcap", "rb") as fh:
        assert {c.compression for c in make_reader(fh).get_summary().chunk_indexes} == {"zstd"}
    size = {k: (tmp_path / k / f"{k}_0.mcap").stat().st_size for k in ("plain", "zstd")}
    assert size["zstd"] < 0.5 * size["plain"]
    assert [bytes(r) for r, _ in anyreader_messages(tmp_path / "zstd")["/joint_states"]] == payloads


def test_split_by_size_and_by_duration(tmp_path):
    write_bag(tmp_path / "size", 600, WriterOptions(chunk_size=4096, max_bag_size=20_000))
    write_bag(tmp_path / "dur", 600, WriterOptions(chunk_size=4096, max_bag_duration=5.0))
    for name in ("size", "dur"):
        bag = open_bag(tmp_path / name)
        assert len(bag.files) > 1, name
        assert sum(f["message_count"] for f in bag.info["files"]) == 601
        assert len(anyreader_messages(tmp_path / name)["/joint_states"]) == 600
    dur = open_bag(tmp_path / "dur").info["files"]
    assert all(f["duration"]["nanoseconds"] < 5e9 for f in dur)
    assert len(dur) == 3  # 12 s of log time, 5 s per file


def test_killed_writer_keeps_every_flushed_chunk(tmp_path):
    """A writer that never closes (SIGKILL): metadata.yaml and the file agree on all flushed chunks."""
    w = BagWriter(tmp_path / "bag", WriterOptions(chunk_size=2000))
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    for i in range(300):
        w.write("/joint_states", joint_state_bytes(i), 10**9 + i)
    flushed = open_bag(tmp_path / "bag").metadata_counts()["/joint_states"]
    scan = scan_file(tmp_path / "bag" / "bag_0.mcap")  # never finished: no footer
    assert not scan.complete and "footer" in scan.problem
    assert scan.counts["/joint_states"] == flushed
    assert 300 - flushed <= 2000 // 60 + 1  # at most the chunk in progress is lost


def test_time_based_flush_bounds_the_loss(tmp_path):
    w = BagWriter(tmp_path / "bag", WriterOptions(flush_period=0.01))
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    w.write("/joint_states", joint_state_bytes(0), 10**9)
    import time

    time.sleep(0.02)
    w.tick()
    assert scan_file(tmp_path / "bag" / "bag_0.mcap").counts["/joint_states"] == 1


def test_existing_or_unwritable_output_is_a_clear_error(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(BagError, match="already exists"):
        BagWriter(tmp_path / "exists")
    (tmp_path / "file").write_text("not a folder")  # unwritable also for root
    with pytest.raises(BagError, match=r"bag '.*file/bag': cannot create the bag folder"):
        BagWriter(tmp_path / "file" / "bag")


def test_write_error_names_the_bag(tmp_path):
    """A failing device (here: /dev/full) is reported at the chunk write, not lost silently."""
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    w = BagWriter(tmp_path / "bag", WriterOptions(chunk_size=100, fsync=False))
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    w._stream = open("/dev/full", "wb")
    w._writer._stream = w._stream
    with pytest.raises(BagError, match=r"bag '.*bag'.*(No space|failed)"):
        for i in range(10):
            w.write("/joint_states", joint_state_bytes(i), i)


def test_unknown_type_is_rejected(tmp_path):
    w = BagWriter(tmp_path / "bag")
    with pytest.raises(BagError, match="no_such_pkg"):
        w.add_topic("/x", "no_such_pkg/msg/Thing")
    w.close()


def test_topic_filter_follows_rosbag2_rules():
    from fly_g1_sim.bag.recorder import TopicFilter

    f = TopicFilter(all=True, exclude="^/rosout$")
    assert f.wants("/joint_states") and not f.wants("/rosout") and not f.wants("/_hidden/x")
    g = TopicFilter(all=False, topics=("/clock", "/_private"), regex="^/fly_g1/")
    assert g.wants("/clock") and g.wants("/_private") and g.wants("/fly_g1/events")
    assert not g.wants("/imu")
    with pytest.raises(BagError, match="nothing to record"):
        TopicFilter(all=False)
    with pytest.raises(BagError, match="invalid regex"):
        TopicFilter(regex="(")


def test_recorder_core_keeps_a_write_error_and_counts_drops(tmp_path):
    """A write failure in the writer thread is kept and raised at close; later messages count as drops."""
    from fly_g1_sim.bag.recorder import RecorderCore

    w = BagWriter(tmp_path / "bag", WriterOptions(chunk_size=100, fsync=False))
    core = RecorderCore(w, queue_size=1000)
    core.add_topic("/joint_states", "sensor_msgs/msg/JointState", [])
    for i in range(5):
        core.offer("/joint_states", joint_state_bytes(i), i)
    assert wait_until(lambda: core.stats.written == 5)
    w._stream.close()  # the file goes away under the writer (like a failing disk)
    core.offer("/joint_states", joint_state_bytes(9), 9)
    assert wait_until(lambda: core.error is not None)
    assert not core.offer("/joint_states", joint_state_bytes(10), 10)
    assert core.stats.dropped >= 1
    with pytest.raises(BagError, match=r"bag '.*bag'"):
        core.close()


def wait_until(predicate, timeout: float = 5.0) -> bool:
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


def test_recorder_core_does_not_count_a_chunk_it_failed_to_write(tmp_path):
    """A full disk (ENOSPC) at a chunk write: the chunk's messages are lost, not written; counts add up."""
    import errno
    import os

    from fly_g1_sim.bag.recorder import RecorderCore

    size = len(joint_state_bytes(0)) + 31  # what a message adds to the chunk in progress
    w = BagWriter(tmp_path / "bag", WriterOptions(chunk_size=4 * size, flush_period=3600.0, fsync=False))
    core = RecorderCore(w, queue_size=1000)
    core.add_topic("/joint_states", "sensor_msgs/msg/JointState", [])
    for i in range(4):  # the fourth message fills the first chunk: written
        core.offer("/joint_states", joint_state_bytes(i), i)
    assert wait_until(lambda: core.stats.written == 4)

    def full(data: bytes) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    w._writer._write = full  # every later write of the MCAP file fails as on a full disk
    for i in range(4, 8):  # the second chunk: its write fails at the eighth message
        core.offer("/joint_states", joint_state_bytes(i), i)
    assert wait_until(lambda: core.error is not None)
    with pytest.raises(BagError, match="No space left on device"):
        core.close()
    s = core.stats
    assert s.written == 4 and s.per_topic["/joint_states"] == 4  # the first chunk only
    assert s.lost == 4 and s.received == s.written + s.dropped + s.lost
    assert "lost 4" in core.stats_line(1)
