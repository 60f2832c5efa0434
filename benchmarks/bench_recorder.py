"""Recorder throughput and memory while recording the full lockstep graph.

Usage: ``source env.sh && python benchmarks/bench_recorder.py [--duration 60] [--controller t_graph]``.
For each of ``publish_full_state`` false and true it runs sim_node (``mode:=lockstep``,
``end_on_termination:=false`` so every period is simulated and published), policy_node (t_graph) and
``ros2 bag record -a`` for ``--duration`` seconds, samples the recorder's resident memory (psutil) every
second (printed every ``--report`` seconds while it runs), stops it with SIGINT and prints: lockstep
steps/s (from the recorded /clock), messages/s, MB/s (CDR bytes recorded), MB per 12 s episode (600 policy
periods), drops (recorder queue full) and the queue's high-water mark, per-topic message counts, and
recorder RSS: first/last sample, max,
at every ``--report`` mark, and its least-squares slope [MiB/min] over the whole run and over its second
half (start-up and the first DDS history allocations excluded: flat = bounded memory; run
``--duration 3600 --only true`` for the one-hour check). ``--trace-heap 1`` also traces the recorder's
Python heap (tracemalloc; slower) and prints its size and top growth sites at every mark, which tells
Python-object growth from DDS / allocator growth. All processes run on a random ROS_DOMAIN_ID with the
loopback-only profile and are always stopped.
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))

from test_support.processes import ProcessGroup  # noqa: E402

EPISODE_STEPS = 600
PER_PERIOD = {
    "sim_node": ("/clock", "/joint_states", "/imu", "/fly_g1/odom"),
    "policy_node": ("/fly_g1/joint_targets", "/fly_g1/core_state"),
}
"""Topics each node publishes once per policy period (lockstep, full h on)."""
CLOSED = re.compile(r"closed: received (\d+), written (\d+), dropped (\d+), queued \d+ \(max (\d+)\)")
HEAP = re.compile(r"python heap .*")


def ros_env() -> dict[str, str]:
    env = os.environ.copy()
    env["ROS_DOMAIN_ID"] = str(random.randint(110, 200))
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(ROOT / "ros" / "fastdds_loopback.xml")
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    env["PYTHONUNBUFFERED"] = "1"
    for var in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
        env.pop(var, None)
    return env


def rss_mib(pid: int) -> float:
    """Largest RSS among the process and its children [MiB] (bin/ros2 execs python, so usually itself)."""
    proc = psutil.Process(pid)
    procs = [proc, *proc.children(recursive=True)]
    return max(p.memory_info().rss for p in procs) / 2**20


def rss_parts_mib(pid: int) -> dict[str, float] | None:
    """Resident memory of ``pid`` by kind [MiB] from /proc/<pid>/smaps: the main malloc heap ([heap]: the main
    thread, where rclpy hands over messages), other anonymous memory (thread arenas, Python arenas, DDS),
    file-backed (libraries). None where smaps cannot be read (not Linux)."""
    kinds = {"heap": 0, "anon": 0, "file": 0}
    kind = "anon"
    try:
        with open(f"/proc/{pid}/smaps", encoding="utf-8") as fh:
            for line in fh:
                head = line.split()
                if len(head) >= 5 and "-" in head[0] and not head[0].endswith(":"):
                    name = head[5] if len(head) > 5 else ""
                    kind = "heap" if name == "[heap]" else "file" if name.startswith("/") else "anon"
                elif head and head[0] == "Rss:":
                    kinds[kind] += int(head[1])
    except OSError:
        return None
    return {k: v / 1024 for k, v in kinds.items()}


def rss_breakdown(pid: int) -> str:
    """``heap X, anon Y, file Z`` [MiB] (:func:`rss_parts_mib`); '' where smaps cannot be read."""
    parts = rss_parts_mib(pid)
    return ", ".join(f"{k} {v:.1f}" for k, v in parts.items()) if parts else ""


def slope_mib_per_min(ts: np.ndarray, mem: np.ndarray) -> float:
    """Least-squares slope of RSS [MiB] over time ts [s], in MiB/min (nan with fewer than 3 samples)."""
    return float(np.polyfit(ts / 60.0, mem, 1)[0]) if len(ts) > 2 else float("nan")


def run(
    full_state: bool, duration: float, controller: str, workdir: Path, report: float, trace_heap: int
) -> dict:
    from fly_g1_sim.bag.heap_trace import TRACEMALLOC_ENV
    from fly_g1_sim.bag.reader import open_bag

    env = ros_env()
    rec_env = dict(env, **({TRACEMALLOC_ENV: str(trace_heap)} if trace_heap > 0 else {}))
    group = ProcessGroup()
    bag = workdir / f"bench_full_{str(full_state).lower()}"
    try:
        rec = group.start(["ros2", "bag", "record", "-a", "-o", str(bag)], rec_env)
        sim_args = ["mode:=lockstep", "max_steps:=0", "end_on_termination:=false", "wait_for_policy:=60.0"]
        sim = group.start(
            [
                "ros2",
                "run",
                "fly_g1_sim",
                "sim_node",
                "--ros-args",
                *[x for a in sim_args for x in ("-p", a)],
            ],
            env,
        )
        if not rec.wait_for_output("subscribed to /joint_states", 60):
            raise RuntimeError(rec.output() + sim.output())
        pol_args = [f"controller:={controller}", f"publish_full_state:={str(full_state).lower()}"]
        pol = group.start(
            [
                "ros2",
                "run",
                "fly_g1_sim",
                "policy_node",
                "--ros-args",
                *[x for a in pol_args for x in ("-p", a)],
            ],
            env,
        )
        if not rec.wait_for_output("subscribed to /fly_g1/joint_targets", 60):
            raise RuntimeError(rec.output() + pol.output())
        rss: list[tuple[float, float]] = []
        marks: list[tuple[float, float]] = []
        start = time.monotonic()
        next_report = report
        while time.monotonic() - start < duration:
            rss.append((time.monotonic() - start, rss_mib(rec.proc.pid)))
            if rss[-1][0] >= next_report:
                next_report += report
                marks.append(rss[-1])
                heap = HEAP.findall(rec.output())
                parts = rss_breakdown(rec.proc.pid)
                print(
                    f"  t = {rss[-1][0] / 60:5.1f} min: recorder RSS {rss[-1][1]:.1f} MiB"
                    + (f" ({parts} MiB)" if parts else "")
                    + (f"; {heap[-1]}" if heap else ""),
                    flush=True,
                )
            if rec.proc.poll() is not None:
                raise RuntimeError("recorder exited early:\n" + rec.output()[-3000:])
            time.sleep(1.0)
        group.stop(pol)
        group.stop(sim)
        group.stop(rec, grace=30.0)
        m = CLOSED.search(rec.output())
        if m is None:
            raise RuntimeError("recorder did not close its bag:\n" + rec.output()[-3000:])
        received, written, dropped, max_queued = (int(x) for x in m.groups())
    finally:
        group.stop_all()
    b = open_bag(bag)
    counts = b.metadata_counts()
    info = b.info
    span = info["duration"]["nanoseconds"] / 1e9
    # one pass: CDR bytes, and the recording's busy part (the policy's first to last answer)
    nbytes, steps, first, last = 0, 0, 0, 0
    for msg in b.messages():
        nbytes += len(msg.data)
        if msg.topic == "/fly_g1/joint_targets":
            first = msg.log_time_ns if steps == 0 else first
            last, steps = msg.log_time_ns, steps + 1
    busy = (last - first) / 1e9 if steps > 1 else span
    bag_mb = sum(p.stat().st_size for p in bag.glob("*.mcap")) / 1e6
    ts, mem = np.array(rss).T
    half = ts >= ts[-1] / 2
    shutil.rmtree(bag, ignore_errors=True)
    total = sum(counts.values())
    # per node, the topics it publishes once per policy period have equal counts up to the start-up (each
    # topic is recorded from its discovery on); a larger spread means messages were lost before the
    # recorder took them (e.g. a subscription history shorter than a backlog)
    spreads = {
        node: max(counts.get(t, 0) for t in topics) - min(counts.get(t, 0) for t in topics)
        for node, topics in PER_PERIOD.items()
    }
    return {
        "full_state": full_state,
        "steps_per_s": steps / busy,
        "messages_per_s": total / span,
        "mb_per_s": nbytes / 1e6 / span,
        "mb_per_episode": nbytes / 1e6 / max(steps, 1) * EPISODE_STEPS,
        "bag_mb": bag_mb,
        "received": received,
        "written": written,
        "dropped": dropped,
        "max_queued": max_queued,
        "counts": counts,
        "per_period_spread": spreads,
        "rss_start": float(mem[0]),
        "rss_end": float(mem[-1]),
        "rss_max": float(mem.max()),
        "rss_slope": slope_mib_per_min(ts, mem),
        "rss_slope_second_half": slope_mib_per_min(ts[half], mem[half]),
        "rss_second_half": (float(mem[half][0]), float(mem[half][-1])),
        "rss_quartiles": [float(mem[int(q * (len(mem) - 1))]) for q in (0.25, 0.5, 0.75)],
        "rss_marks": marks,
        "duration": span,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="[s] recording time per configuration")
    ap.add_argument("--controller", default="t_graph")
    ap.add_argument("--only", choices=("false", "true"), help="only this publish_full_state setting")
    ap.add_argument("--report", type=float, default=300.0, help="[s] RSS report period during the run")
    ap.add_argument(
        "--trace-heap",
        type=int,
        default=0,
        metavar="FRAMES",
        help="trace the recorder's Python heap (tracemalloc, this many frames) and report its growth",
    )
    args = ap.parse_args()
    print(
        f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}"
    )
    settings = [args.only == "true"] if args.only else [False, True]
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        for full in settings:
            label = "on" if full else "off"
            print(f"\n-- recording with full h {label} for {args.duration:.0f} s", flush=True)
            r = run(full, args.duration, args.controller, Path(tmp), args.report, args.trace_heap)
            print(
                f"\n== full h {'on' if full else 'off'} ({args.controller}, lockstep, "
                f"{r['duration']:.1f} s recorded)"
            )
            print(f"lockstep rate:       {r['steps_per_s']:.1f} steps/s")
            print(f"messages/s:          {r['messages_per_s']:.1f}")
            print(f"MB/s (CDR):          {r['mb_per_s']:.3f}")
            print(
                f"MB per 12 s episode: {r['mb_per_episode']:.2f}  (bag on disk {r['bag_mb']:.1f} MB in total)"
            )
            print(
                f"received/written/dropped: {r['received']}/{r['written']}/{r['dropped']} "
                f"(writer queue at most {r['max_queued']} messages)"
            )
            print(
                f"recorder RSS:        start {r['rss_start']:.1f} MiB, end {r['rss_end']:.1f} MiB, "
                f"max {r['rss_max']:.1f} MiB, slope {r['rss_slope']:+.2f} MiB/min, at 25/50/75% "
                + "/".join(f"{v:.1f}" for v in r["rss_quartiles"])
                + " MiB"
            )
            h0, h1 = r["rss_second_half"]
            slope2 = r["rss_slope_second_half"]
            print(f"second half:         RSS {h0:.1f} -> {h1:.1f} MiB, slope {slope2:+.3f} MiB/min")
            if r["rss_marks"]:
                print(
                    "RSS every report:    "
                    + ", ".join(f"{t / 60:.0f} min {m:.1f}" for t, m in r["rss_marks"])
                    + " MiB"
                )
            print("per topic:           " + ", ".join(f"{k} {v}" for k, v in sorted(r["counts"].items())))
            print(
                "per-period spread:   "
                + ", ".join(f"{node} {n}" for node, n in r["per_period_spread"].items())
                + " messages (max - min count over the topics a node publishes every period: a few from"
                " start-up, where each topic is subscribed when discovered; more = lost before recording)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
