"""`ros2 bag info | reindex | play` on good, truncated (recorder killed) and foreign bags."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
from test_bag_writer import write_bag

from fly_g1_sim.bag.writer import BagWriter, WriterOptions


def matched(*topics: str) -> list[str]:
    """`ros2 bag play` options: play once the test's subscriptions of ``topics`` are matched (messages
    sent before matching are lost), instead of a fixed discovery delay."""
    return ["--delay", "0", "--ros-args", "-p", f"wait_for_topics:=[{','.join(repr(t) for t in topics)}]"]


def ros2(*args: str, env=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "fly_g1_sim.cli.ros2", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )


def killed_bag(path, n=400):
    """A bag whose writer stopped without closing, with a torn chunk appended (SIGKILL mid-write)."""
    from test_bag_writer import joint_state_bytes

    w = BagWriter(path, WriterOptions(chunk_size=3000))
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    for i in range(n):
        w.write("/joint_states", joint_state_bytes(i), 10**9 + i * 20_000_000)
    flushed = sum(f.count for f in w.files)
    with open(path / f"{path.name}_0.mcap", "ab") as fh:
        fh.write(b"\x06" + (5000).to_bytes(8, "little") + b"\x00" * 100)  # half a chunk record
    return flushed


def test_info_of_a_good_bag(tmp_path):
    write_bag(tmp_path / "bag", 30)
    res = ros2("bag", "info", str(tmp_path / "bag"))
    assert res.returncode == 0, res.stderr
    assert "Messages:          31" in res.stdout
    assert "Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: 30" in res.stdout
    assert "Finished:          yes" in res.stdout and res.stderr == ""


def test_info_of_a_truncated_bag_reports_it_and_reindex_finishes_it(tmp_path):
    bag = tmp_path / "bag"
    flushed = killed_bag(bag)
    before = (bag / "bag_0.mcap").read_bytes()
    res = ros2("bag", "info", str(bag))
    assert res.returncode == 0, res.stderr
    assert f"Messages:          {flushed}" in res.stdout and "Finished:          no" in res.stdout
    assert "bag_0.mcap: unreadable after byte" in res.stderr or "truncated" in res.stderr
    assert "reindex" in res.stderr
    assert (bag / "bag_0.mcap").read_bytes() == before  # info writes nothing
    res = ros2("bag", "reindex", str(bag))
    assert res.returncode == 0, res.stderr
    assert (bag / "bag_0.mcap.unfinished").read_bytes() == before  # the original is kept
    from test_bag_writer import anyreader_messages

    assert len(anyreader_messages(bag)["/joint_states"]) == flushed
    res = ros2("bag", "info", str(bag))
    assert "Finished:          yes" in res.stdout and res.stderr == ""


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda d: None, "no metadata.yaml and no .mcap files"),
        (lambda d: (d / "metadata.yaml").write_text("just: [a, list"), "not valid YAML"),
        (lambda d: (d / "metadata.yaml").write_text("other_tool: {}\n"), "no rosbag2_bagfile_information"),
    ],
)
def test_foreign_folders_get_a_clear_error(tmp_path, make, expected):
    d = tmp_path / "foreign"
    d.mkdir()
    make(d)
    res = ros2("bag", "info", str(d))
    assert res.returncode == 1
    assert str(d) in res.stderr and expected in res.stderr
    assert "Traceback" not in res.stderr


def test_foreign_storage_file_and_sqlite_bag(tmp_path):
    write_bag(tmp_path / "bag", 5)
    shutil.copy(tmp_path / "bag" / "metadata.yaml", tmp_path / "meta.bak")
    (tmp_path / "bag" / "bag_0.mcap").write_bytes(b"SQLite format 3\x00" + b"\x00" * 100)
    res = ros2("bag", "info", str(tmp_path / "bag"))
    assert res.returncode == 1 and "bag_0.mcap" in res.stderr and "not an MCAP file" in res.stderr
    text = (
        (tmp_path / "meta.bak").read_text().replace("storage_identifier: mcap", "storage_identifier: sqlite3")
    )
    (tmp_path / "bag" / "metadata.yaml").write_text(text)
    res = ros2("bag", "play", str(tmp_path / "bag"))
    assert res.returncode == 1 and "storage 'sqlite3' is not supported" in res.stderr


def test_missing_bag_and_bad_rate_errors(tmp_path):
    res = ros2("bag", "play", str(tmp_path / "nope"))
    assert res.returncode == 1 and "does not exist" in res.stderr
    write_bag(tmp_path / "bag", 5)
    res = ros2("bag", "play", str(tmp_path / "bag"), "-r", "-2")
    assert res.returncode == 1 and "rate must be >= 0" in res.stderr
    res = ros2("bag", "record", "-a", "--compression-mode", "file")
    assert res.returncode == 1 and "not supported" in res.stderr


@pytest.mark.ros
def test_play_publishes_clock_and_joint_states_at_the_recorded_rate(ros_env, procs, tmp_path):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from test_support.rosclient import RosClient

    payloads = write_bag(tmp_path / "bag", 100)  # 2 s of 50 Hz joint states, no /clock recorded
    with RosClient(ros_env) as client:
        states = client.collect("/joint_states", JointState, 200)
        clocks = client.collect("/clock", Clock, 200)
        play = procs.start(
            ["ros2", "bag", "play", str(tmp_path / "bag"), "-r", "2", *matched("/joint_states", "/clock")],
            ros_env,
        )
        assert client.wait_until(lambda: len(states) >= 100, 30), play.output()
        assert play.proc.wait(timeout=20) == 0, play.output()
    times = [t for t, _ in states.items]
    assert 0.3 < times[-1] - times[0] < 2.0  # 1.98 s of log time at rate 2 ~ 1 s
    assert [m.position[0] for m in states.messages] == [float(i) for i in range(100)]
    assert len(clocks) >= 45  # synthesized at 50 Hz of bag time
    assert len(payloads) == 100


@pytest.mark.ros
def test_play_as_fast_as_possible(ros_env, procs, tmp_path):
    from sensor_msgs.msg import JointState

    from test_support.rosclient import RosClient

    write_bag(tmp_path / "bag", 100)
    with RosClient(ros_env) as client:
        states = client.collect("/joint_states", JointState, 500)
        play = procs.start(
            ["ros2", "bag", "play", str(tmp_path / "bag"), "-r", "0", *matched("/joint_states")], ros_env
        )
        assert client.wait_until(lambda: len(states) >= 100, 30), play.output()
    times = [t for t, _ in states.items]
    assert times[-1] - times[0] < 0.5
