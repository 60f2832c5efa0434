"""The whole headless study (147 episodes + probes) against the physics-only floor, in one run.

Prints: wall time of ``fly-g1 study`` (headless, all workers), its split summed over episodes (physics and
loop = episode wall - policy - probes; policy; probes; I/O), and the physics-only floor: every recorded
episode re-stepped open loop from its recorded targets (same number of mj_step calls) on one core, scaled
by the number of workers. Run: ``python benchmarks/bench_study.py [--checkpoint FILE] [--workers N]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fly_g1_sim.runner import Simulator
from fly_g1_sim.study.records import load_episode, read_jsonl
from fly_g1_sim.terrain import make_terrain


def physics_floor(out: Path, rows: list[dict]) -> float:
    """Seconds to re-step every recorded episode from its recorded targets (one process)."""
    sim = Simulator(make_terrain("flat"))
    total = 0.0
    for row in rows:
        ep = load_episode(out / "episodes" / f"{row['run_id']}.npz")
        sim.reset(make_terrain(row["terrain"]), speed=row["speed"], yaw=row["yaw_offset"])
        start = time.perf_counter()
        for targets in ep["targets"]:
            sim.step(targets)
        total += time.perf_counter() - start
    return total


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default="", help="T_graph checkpoint (default: the shipped one)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load {os.getloadavg()}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study"
        cmd = [
            sys.executable,
            "-m",
            "fly_g1_sim.cli.main",
            "study",
            "--out",
            str(out),
            "--workers",
            str(args.workers),
        ]
        if args.checkpoint:
            cmd += ["--checkpoint", args.checkpoint]
        start = time.perf_counter()
        subprocess.run([*cmd, "--no-progress"], check=True)
        wall = time.perf_counter() - start
        rows = read_jsonl(out / "results.jsonl")
        probes = read_jsonl(out / "probes.jsonl")
        ep_wall = sum(r["wall_s"] for r in rows)
        policy = sum(r.get("policy_s", 0.0) for r in rows)
        probe = sum(r.get("probe_s", 0.0) for r in rows)
        io = sum(r.get("io_s", 0.0) for r in rows)
        floor = physics_floor(out, rows)
        steps = sum(r["steps"] for r in rows)
    print(
        f"study: {len(rows)} episodes, {steps} policy calls, {len(probes)} probe states "
        f"({6 * len(probes)} counterfactual calls), {args.workers} workers"
    )
    print(f"wall {wall:.1f} s (target <= 180 s)")
    print(
        "split, summed over episodes (CPU-seconds in the workers): "
        f"physics+loop {ep_wall - policy - probe:.1f} s, "
        f"policy {policy:.1f} s, probes {probe:.1f} s, I/O {io:.1f} s"
    )
    print(
        f"physics-only floor: {floor:.1f} s on one core = {floor / args.workers:.1f} s on {args.workers}; "
        f"wall / floor = {wall / (floor / args.workers):.2f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
