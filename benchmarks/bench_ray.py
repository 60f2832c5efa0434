"""The study on the local process pool and on Ray, in one run: both walls and their ratio (goal: Ray
within 1.15x of the local pool), and whether the two study directories are bit-identical.

Each executor runs ``fly-g1 study`` into a fresh directory with the same ``--workers`` (the local pool's
processes; the CPUs of the head Ray starts for the study, whose start and stop are inside its wall).
Run: ``python benchmarks/bench_ray.py [--only TEXT] [--workers N] [--checkpoint FILE]`` (default: the
whole study, 147 runs; ``--only flat`` gives its 21 flat-ground runs).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fly_g1_study.digest import study_digests

ROOT = Path(__file__).resolve().parents[1]


def timed_study(out: Path, args: argparse.Namespace, *extra: str) -> float:
    """Wall time (s) of ``fly-g1 study --out out`` with the benchmark's options and ``extra``."""
    cmd = [sys.executable, "-m", "fly_g1_study.main", "study", "--out", str(out), "--no-progress"]
    cmd += ["--workers", str(args.workers), *extra]
    if args.only:
        cmd += ["--only", args.only]
    if args.checkpoint:
        cmd += ["--checkpoint", args.checkpoint]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def digest(study: Path) -> str:
    """The ``all`` digest of ``study`` (:func:`fly_g1_study.digest.study_digests`), 16 hex digits."""
    return study_digests(study)["all"][:16]


def timed_pair(tmp: Path, args: argparse.Namespace, ray_first: bool) -> dict[str, float]:
    """Walls (s) of the local and Ray studies (and of Ray on a head started beforehand with
    ``--address-too``) into fresh folders of ``tmp``; raises if any two of them differ in their records."""
    order = ("ray", "local") if ray_first else ("local", "ray")
    walls = {
        name: timed_study(tmp / name, args, *(("--executor", "ray") if name == "ray" else ()))
        for name in order
    }
    if args.address_too:
        from fly_g1_sim.ray_cluster import start_head

        head, address = start_head(args.workers, 256, tmp / "head_logs")
        try:
            walls["address"] = timed_study(tmp / "address", args, "--executor", "ray", "--address", address)
        finally:
            head.stop()
    digests = {name: digest(tmp / name) for name in walls}
    if len(set(digests.values())) != 1:
        raise SystemExit(f"records differ between executors: {digests}")
    return walls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default="", help="run only planned runs whose id contains this text")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--checkpoint", default="", help="T_graph checkpoint (default: the shipped one)")
    ap.add_argument("--repeats", type=int, default=3, help="pairs of studies to time (default 3)")
    ap.add_argument("--address-too", action="store_true", help="also time Ray on a head started beforehand")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    print(
        f"machine: {platform.machine()} {platform.processor()}, {os.cpu_count()} CPUs, "
        f"load {os.getloadavg()}; runs: {args.only or 'all'}, workers {args.workers}"
    )
    ratios: dict[str, list[float]] = {}
    for i in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            walls = timed_pair(Path(tmp), args, ray_first=i % 2 == 1)
            n = sum(1 for _ in (Path(tmp) / "local" / "episodes").glob("*.npz"))
        line = ", ".join(f"{k} {v:.1f} s" for k, v in walls.items())
        for k in walls.keys() - {"local"}:
            ratios.setdefault(k, []).append(walls[k] / walls["local"])
        print(f"pair {i + 1} ({n} runs, {'Ray' if i % 2 else 'local'} first): {line}; records bit-identical")
    for k, r in ratios.items():
        label = "Ray" if k == "ray" else "Ray on a head started beforehand"
        each = " ".join(f"{x:.3f}" for x in r)
        print(f"{label} / local: median {statistics.median(r):.3f}x (goal 1.15); pairs {each}")
    print(f"load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
