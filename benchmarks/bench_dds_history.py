"""Benchmark: resident memory of a raw rclpy subscriber that only counts (issue #6), per history depth.

Usage: ``source env.sh && python benchmarks/bench_dds_history.py [--depths 10 1000] [--duration 240]``

For each ``--depths`` value it starts, on its own random ROS_DOMAIN_ID with the loopback-only profile, a
publisher process sending six topics at ``--rate`` periods/s (std_msgs/String payloads of the graph's message
sizes per period, as ``bench_writer_memory.py``; reliable, KEEP_LAST depth) and a sink process whose raw
subscriptions (same depth) only count what they take, spun by ``rclpy.spin_once`` on the main thread as
the recorder node does. It prints the sink's RSS every ``--report`` seconds and its change after the first
report. No recorder code runs: what grows here is rclpy / Fast DDS (e.g. the subscription history filling to
its depth after a backlog); growth seen in ``bench_recorder.py`` but in neither this benchmark nor
``bench_writer_memory.py`` belongs to the recorder's own hand-over queue.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "test"))

from bench_recorder import ros_env  # noqa: E402
from bench_writer_memory import PERIOD  # noqa: E402

from test_support.processes import ProcessGroup  # noqa: E402

COMMON = """
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
depth, rate, duration, report = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
sizes = [int(s) for s in sys.argv[5].split(",")]
qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
rclpy.init()
"""
PUBLISHER = (
    COMMON
    + """
node = rclpy.create_node("bench_dds_publisher")
pubs = [(node.create_publisher(String, f"/bench/t{i}", qos), String(data="x" * n))
        for i, n in enumerate(sizes)]
time.sleep(2.0)
t0, k = time.monotonic(), 0
while time.monotonic() - t0 < duration:
    for pub, msg in pubs:
        pub.publish(msg)
    k += 1
    time.sleep(max(0.0, t0 + k / rate - time.monotonic()))
print(f"published {k * len(pubs)}", flush=True)
"""
)
SINK = (
    COMMON
    + """
def rss():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmRSS:")) / 1024
node = rclpy.create_node("bench_dds_sink")
count = [0]
def take(data):
    count[0] += 1
subs = [node.create_subscription(String, f"/bench/t{i}", take, qos, raw=True) for i in range(len(sizes))]
t0 = last = time.monotonic()
print("sink ready", flush=True)
while time.monotonic() - t0 < duration + 4.0:
    rclpy.spin_once(node, timeout_sec=0.1)
    if time.monotonic() - last >= report:
        last = time.monotonic()
        print(f"mark {last - t0:.0f} {count[0]} {rss():.2f}", flush=True)
print(f"taken {count[0]}", flush=True)
"""
)
MARK = re.compile(r"mark (\d+) (\d+) ([\d.]+)")


def run(depth: int, rate: float, duration: float, report: float) -> list[tuple[int, int, float]]:
    """(seconds, messages taken, sink RSS MiB) at every report of one depth."""
    env = ros_env()
    sizes = ",".join(str(size) for _, _, size in PERIOD)
    args = [str(depth), str(rate), str(duration), str(report), sizes]
    group = ProcessGroup()
    try:
        sink = group.start([sys.executable, "-c", SINK, *args], env)
        if not sink.wait_for_output("sink ready", 60):
            raise RuntimeError(sink.output())
        group.start([sys.executable, "-c", PUBLISHER, *args], env)
        end = time.monotonic() + duration + 60
        while sink.proc.poll() is None and time.monotonic() < end:
            time.sleep(1.0)
        out = sink.output()
    finally:
        group.stop_all()
    return [(int(t), int(n), float(m)) for t, n, m in MARK.findall(out)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--depths", type=int, nargs="+", default=[10, 1000], help="history depths to compare")
    ap.add_argument("--rate", type=float, default=1000.0, help="[periods/s] publish rate (6 messages each)")
    ap.add_argument("--duration", type=float, default=240.0, help="[s] publishing time per depth")
    ap.add_argument("--report", type=float, default=15.0, help="[s] RSS report period")
    args = ap.parse_args()
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores")
    for depth in args.depths:
        marks = run(depth, args.rate, args.duration, args.report)
        print(f"\n== depth {depth}")
        for t, n, m in marks:
            print(f"  {t:5d} s  {n:>9,} msgs taken  sink RSS {m:6.2f} MiB")
        if len(marks) >= 2:
            first, last = marks[0], marks[-1]
            print(
                f"sink RSS after the first report: {first[2]:.2f} -> {last[2]:.2f} MiB "
                f"({last[2] - first[2]:+.2f} MiB over {last[1] - first[1]:,} messages), max "
                f"{max(m for _, _, m in marks):.2f} MiB"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
