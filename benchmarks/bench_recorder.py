"""Recorder throughput and memory while recording the full lockstep graph.

Usage: ``source env.sh && python benchmarks/bench_recorder.py [--duration 60] [--controller t_graph]``.
For each of ``publish_full_state`` false and true it runs sim_node (``mode:=lockstep``,
``end_on_termination:=false`` so every period is simulated and published), policy_node (t_graph) and
``ros2 bag record -a`` for ``--duration`` seconds, samples the recorder's resident memory (psutil) every
second, stops it with SIGINT and prints: lockstep steps/s (from the recorded /clock), messages/s, MB/s
(CDR bytes recorded), MB per 12 s episode (600 policy periods), drops (recorder queue full), per-topic
message counts, and recorder RSS at start/end with its least-squares slope [MiB/min] over the run
(flat = bounded memory; run ``--duration 3600`` for the one-hour check). All processes run on a random
ROS_DOMAIN_ID with the loopback-only profile and are always stopped.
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
CLOSED = re.compile(r"closed: received (\d+), written (\d+), dropped (\d+)")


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


def run(full_state: bool, duration: float, controller: str, workdir: Path) -> dict:
    from fly_g1_sim.bag.reader import open_bag

    env = ros_env()
    group = ProcessGroup()
    bag = workdir / f"bench_full_{str(full_state).lower()}"
    try:
        rec = group.start(["ros2", "bag", "record", "-a", "-o", str(bag)], env)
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
        start = time.monotonic()
        while time.monotonic() - start < duration:
            rss.append((time.monotonic() - start, rss_mib(rec.proc.pid)))
            time.sleep(1.0)
        group.stop(pol)
        group.stop(sim)
        group.stop(rec, grace=30.0)
        m = CLOSED.search(rec.output())
        if m is None:
            raise RuntimeError("recorder did not close its bag:\n" + rec.output()[-3000:])
        received, written, dropped = (int(x) for x in m.groups())
    finally:
        group.stop_all()
    b = open_bag(bag)
    counts = b.metadata_counts()
    nbytes = sum(len(msg.data) for msg in b.messages())
    info = b.info
    span = info["duration"]["nanoseconds"] / 1e9
    # the recording's busy part: from the policy's first to its last answer
    t = [msg.log_time_ns for msg in b.messages({"/fly_g1/joint_targets"})]
    busy = (t[-1] - t[0]) / 1e9 if len(t) > 1 else span
    steps = len(t)
    bag_mb = sum(p.stat().st_size for p in bag.glob("*.mcap")) / 1e6
    ts, mem = np.array(rss).T
    slope = float(np.polyfit(ts / 60.0, mem, 1)[0]) if len(ts) > 2 else float("nan")
    shutil.rmtree(bag, ignore_errors=True)
    total = sum(counts.values())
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
        "counts": counts,
        "rss_start": float(mem[0]),
        "rss_end": float(mem[-1]),
        "rss_max": float(mem.max()),
        "rss_slope": slope,
        "rss_quartiles": [float(mem[int(q * (len(mem) - 1))]) for q in (0.25, 0.5, 0.75)],
        "duration": span,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="[s] recording time per configuration")
    ap.add_argument("--controller", default="t_graph")
    ap.add_argument("--only", choices=("false", "true"), help="only this publish_full_state setting")
    args = ap.parse_args()
    print(
        f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}"
    )
    settings = [args.only == "true"] if args.only else [False, True]
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        for full in settings:
            r = run(full, args.duration, args.controller, Path(tmp))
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
            print(f"received/written/dropped: {r['received']}/{r['written']}/{r['dropped']}")
            print(
                f"recorder RSS:        start {r['rss_start']:.1f} MiB, end {r['rss_end']:.1f} MiB, "
                f"max {r['rss_max']:.1f} MiB, slope {r['rss_slope']:+.2f} MiB/min, at 25/50/75% "
                + "/".join(f"{v:.1f}" for v in r["rss_quartiles"])
                + " MiB"
            )
            print("per topic:           " + ", ".join(f"{k} {v}" for k, v in sorted(r["counts"].items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
