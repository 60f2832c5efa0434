"""The whole study (147 episodes + probes): headless against the physics-only floor, or the ROS graph.

Headless (default) prints: wall time of ``fly-g1 study`` (headless, all workers), its split summed over
episodes (physics and loop = episode wall - policy - probes; policy; probes; I/O), and the physics-only
floor: every recorded episode re-stepped open loop from its recorded targets (same number of mj_step calls)
on one core, scaled by the number of workers. Run: ``python benchmarks/bench_study.py [--checkpoint FILE]
[--workers N]``.

``--backend ros`` runs ``fly-g1 study --backend ros`` (one live lockstep graph per group of runs, reset
between episodes) and prints its wall time, simulated time (policy calls / 50 Hz) and real-time factor
(simulated / wall, also over the summed per-run walls, reset to the end of the episode: the graphs'
start-up is not in them), successes per controller, probe states,
and, against ``--compare DIR`` (default: results/study, the headless study), whether the rows and probe
lines agree. ``--out DIR`` keeps (and resumes) the study directory; ``--existing`` only summarises it
(its total wall is then not measured: give it with ``--wall S``, e.g. from the ``fly-g1 study`` line).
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
from fly_g1_sim.terrain import make_terrain
from fly_g1_study.records import load_episode, read_jsonl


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


def timed_study(out: Path, checkpoint: str, *extra: str) -> float:
    """Run ``fly-g1 study --out out [extra]`` (no progress bar) and return its wall time (s)."""
    cmd = [sys.executable, "-m", "fly_g1_study.main", "study", "--out", str(out), *extra]
    if checkpoint:
        cmd += ["--checkpoint", checkpoint]
    start = time.perf_counter()
    subprocess.run([*cmd, "--no-progress"], check=True)
    return time.perf_counter() - start


def ros_study(args: argparse.Namespace) -> int:
    """Run (or, with ``--existing``, read) the ROS-graph study and print its figures."""
    from fly_g1_sim.config import repo_root
    from fly_g1_study.compare import compare_dirs, successes, timing

    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="fly_g1_study_ros_"))
    before = len(read_jsonl(out / "results.jsonl"))
    wall = args.wall  # --existing: the total wall of the run that wrote --out, if known
    if not args.existing:
        wall = timed_study(out, args.checkpoint, "--backend", "ros")
    rows = read_jsonl(out / "results.jsonl")
    t = timing(rows)
    print(f"ROS-graph study {out}: {t['runs']} runs ({before} done before this command), {t['calls']} calls")
    if wall is not None:
        print(
            f"wall {wall:.1f} s for {t['sim_s']:.1f} s simulated: real-time factor {t['sim_s'] / wall:.2f}x"
        )
    print(
        f"summed per-run walls (reset to the end of the episode): {t['run_wall_s']:.1f} s, "
        f"{t['run_wall_s'] / max(t['runs'], 1):.1f} s per run, real-time factor {t['run_rtf']:.2f}x; "
        f"runs redone after an incomplete bag: {t['retried']}"
    )
    compare = Path(args.compare) if args.compare else repo_root() / "results" / "study"
    other = successes(read_jsonl(compare / "results.jsonl"))
    for group, (ok, n) in successes(rows).items():
        ref = f" (compared: {other[group][0]}/{other[group][1]})" if group in other else ""
        print(f"  {group:<18} {ok}/{n} successes{ref}")
    if (compare / "results.jsonl").exists():
        c = compare_dirs(out, compare)
        r, p = c["rows"], c["probes"]
        print(
            f"rows vs {compare}: {r['matched']} matched, exact keys differ in {len(r['exact_differ'])}, "
            f"derived measures in {len(r['close_differ'])}, unmatched {len(r['only_a'])} / {len(r['only_b'])}"
        )
        print(
            f"probe lines: {p['lines_a']} vs {p['lines_b']}, {p['identical']} identical, unmatched "
            f"{len(p['only_a'])} / {len(p['only_b'])}, kinds differ {len(p['kinds_differ'])}, "
            f"max |Delta difference| {p['max_abs_delta_diff']:.3g}"
        )
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default="", help="T_graph checkpoint (default: the shipped one)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--backend", choices=("headless", "ros"), default="headless")
    ap.add_argument("--out", default="", help="ros: study directory to keep / resume (default: a temp one)")
    ap.add_argument("--compare", default="", help="ros: study directory to compare with (results/study)")
    ap.add_argument("--existing", action="store_true", help="ros: only summarise --out, run nothing")
    ap.add_argument(
        "--wall", type=float, help="ros --existing: total wall [s] of the study run that wrote --out"
    )
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load {os.getloadavg()}"
    )
    if args.backend == "ros":
        if args.existing and not args.out:
            ap.error("--existing needs --out")
        return ros_study(args)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study"
        wall = timed_study(out, args.checkpoint, "--workers", str(args.workers))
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
