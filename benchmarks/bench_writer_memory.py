"""Benchmark: resident memory of the bag writer alone (no DDS) over a long recording (issue #6).

Usage: ``source env.sh && python benchmarks/bench_writer_memory.py [--messages 4300000] [--rate 0]``

Drives the recorder's own :class:`RecorderCore` (hand-over queue + writer thread + :class:`BagWriter`, the
options of ``config/recorder.yaml``) with the message mix of the full graph at lockstep with the full h
(per policy period: /clock, joint states, IMU, odometry, joint targets, core state, at approximately their
CDR sizes: ~18 KB per period, as the measured 3.7 MB/s at 196.7 periods/s), from this process's main
thread as the recorder node does, and prints this process's RSS every ``--report`` messages, split into
the main malloc heap, other anonymous memory and file-backed pages, with the least-squares slope in MiB per
million messages over the second half.
The default message count is what a one-hour lockstep recording with the full h receives
(4,255,758 messages, README Benchmarks), so the bag is ~14 GB; the bag is deleted at the end.

Compare with ``bench_recorder.py --duration 3600 --only true``: growth seen there but not here is outside
the writer (rclpy / Fast DDS).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fly_g1_sim.bag.recorder import RecorderCore  # noqa: E402
from fly_g1_sim.bag.writer import BagWriter, WriterOptions  # noqa: E402
from fly_g1_sim.typed_config import load  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_recorder import rss_parts_mib  # noqa: E402

PERIOD = [  # (topic, type, CDR bytes) published per 50 Hz policy period with publish_full_state true
    ("/clock", "rosgraph_msgs/msg/Clock", 12),
    ("/fly_g1/joint_states", "sensor_msgs/msg/JointState", 1_372),
    ("/fly_g1/imu", "sensor_msgs/msg/Imu", 324),
    ("/fly_g1/odom", "nav_msgs/msg/Odometry", 720),
    ("/fly_g1/joint_targets", "sensor_msgs/msg/JointState", 1_144),
    ("/fly_g1/core_state", "std_msgs/msg/Float32MultiArray", 14_476),
]


def options() -> tuple[WriterOptions, int]:
    cfg = load("recorder").recorder_node.ros__parameters
    opts = WriterOptions(
        chunk_size=int(cfg.chunk_size),
        flush_period=float(cfg.flush_period),
        compression=str(cfg.compression),
        fsync=bool(cfg.fsync),
    )
    return opts, int(cfg.queue_size)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--messages", type=int, default=4_255_758, help="messages to record")
    ap.add_argument("--report", type=int, default=250_000, help="messages between RSS reports")
    ap.add_argument(
        "--rate", type=float, default=0.0, help="[policy periods/s] pace (0 = as fast as possible)"
    )
    ap.add_argument("--dir", default=None, help="folder for the bag (default: a temporary folder)")
    args = ap.parse_args()
    opts, queue_size = options()
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores; writer options {opts}")
    payloads = [(topic, bytes(size)) for topic, _, size in PERIOD]
    rows: list[tuple[int, float, dict[str, float]]] = []
    with tempfile.TemporaryDirectory(prefix="bench_writer_", dir=args.dir) as tmp:
        core = RecorderCore(BagWriter(Path(tmp) / "bag", opts), queue_size=queue_size)
        for topic, type_str, _ in PERIOD:
            core.add_topic(topic, type_str, [])
        start, sent, period = time.monotonic(), 0, 0
        while sent < args.messages:
            for topic, data in payloads:
                # a fresh bytes object per message, as rclpy hands over
                while not core.offer(topic, bytes(data)) and core.error is None:
                    core.stats.dropped -= 1  # back-pressure here, not a loss: wait for the writer
                    time.sleep(0.001)
                sent += 1
                if sent % args.report == 0:
                    parts = rss_parts_mib(os.getpid())
                    rows.append((sent, time.monotonic() - start, parts))
                    print(
                        f"  {sent:>9,} msgs, {rows[-1][1]:7.1f} s: RSS {sum(parts.values()):6.1f} MiB "
                        f"(heap {parts['heap']:.1f}, anon {parts['anon']:.1f}, file {parts['file']:.1f})",
                        flush=True,
                    )
            period += 1
            if args.rate > 0:
                time.sleep(max(0.0, start + period / args.rate - time.monotonic()))
        core.close()
        size = sum(p.stat().st_size for p in (Path(tmp) / "bag").glob("*.mcap"))
    wall = time.monotonic() - start
    gb = size / 1e9
    print(f"\nwrote {core.stats.written:,} messages ({gb:.2f} GB) in {wall:.0f} s; error: {core.error}")
    if len(rows) >= 4:
        half = rows[len(rows) // 2 :]
        n = np.array([r[0] for r in half]) / 1e6
        for kind in ("heap", "anon", "file"):
            slope = np.polyfit(n, [r[2][kind] for r in half], 1)[0]
            print(f"second-half slope, {kind:>4}: {slope:+.3f} MiB per million messages")
        total = np.polyfit(n, [sum(r[2].values()) for r in half], 1)[0]
        print(f"second-half slope, RSS : {total:+.3f} MiB per million messages")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
