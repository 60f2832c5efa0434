"""A perturbation sweep of at least 1,000 episodes (config/sweep.yaml plans 1,392) and its episodes per
second, on the local process pool (default) or Ray.

Prints the machine and its load, then: episodes, policy calls and simulated time, the wall of the runs
(pool or cluster start included), episodes per second, policy calls per second and the real-time factor,
the summed per-episode walls, and the wall of the results (table, figures, report). ``--episodes N`` plays
only N of the planned runs, spread evenly over the plan (every kind and controller), for a quick check.
Run: ``python benchmarks/bench_sweep.py [--config sweep] [--episodes N] [--workers N] [--executor ray
[--address HOST:PORT]] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fly_g1_sim.typed_config import load
from fly_g1_study.records import read_jsonl
from fly_g1_study.schemas import SweepConfig
from fly_g1_study.sweep import plan_sweep, run_sweep, write_plan
from fly_g1_study.sweep_results import write_results


def spread(runs: list, n: int) -> list:
    """``n`` runs spread evenly over ``runs`` (all of them when ``n`` <= 0 or >= their number)."""
    if n <= 0 or n >= len(runs):
        return runs
    step = len(runs) / n
    return [runs[int(i * step)] for i in range(n)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="sweep", help="sweep config name or YAML path (default: sweep)")
    ap.add_argument("--episodes", type=int, default=0, help="play only this many runs (default: all)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes / Ray head CPUs")
    ap.add_argument("--executor", choices=("local", "ray"), default="local")
    ap.add_argument("--address", default="", help="ray: HOST:PORT of a running cluster")
    ap.add_argument("--out", default="", help="sweep directory to keep (default: a temp one, removed)")
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load {tuple(round(v, 2) for v in os.getloadavg())}"
    )
    cfg = load(args.config, SweepConfig)
    planned = plan_sweep(cfg)
    runs = spread(planned, args.episodes)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp) / "sweep"
        write_plan(out, cfg, runs)
        start = time.perf_counter()
        run_sweep(cfg, runs, out, args.executor, args.address, args.workers, progress=False)
        wall = time.perf_counter() - start
        rows = read_jsonl(out / "results.jsonl")
        start = time.perf_counter()
        write_results(out, cfg.confidence, cfg.bootstrap)
        results_wall = time.perf_counter() - start
    calls = sum(r["steps"] for r in rows)
    hz = 50.0
    ep_walls = sum(r["wall_s"] for r in rows)
    print(
        f"sweep {args.config}: {len(rows)} episodes of {len(planned)} planned, {calls} policy calls "
        f"({calls / hz:.0f} s simulated), executor {args.executor}, {args.workers} workers"
    )
    print(
        f"wall {wall:.1f} s: {len(rows) / wall:.2f} episodes/s, {calls / wall:.0f} policy calls/s, "
        f"real-time factor {calls / hz / wall:.1f}x"
    )
    print(f"summed episode walls {ep_walls:.1f} s; results (table, figures, report) {results_wall:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
