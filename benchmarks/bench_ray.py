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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default="", help="run only planned runs whose id contains this text")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--checkpoint", default="", help="T_graph checkpoint (default: the shipped one)")
    args = ap.parse_args()
    print(
        f"machine: {platform.machine()} {platform.processor()}, {os.cpu_count()} CPUs, "
        f"load {os.getloadavg()}; runs: {args.only or 'all'}, workers {args.workers}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        local = timed_study(Path(tmp) / "local", args)
        ray = timed_study(Path(tmp) / "ray", args, "--executor", "ray")
        same = digest(Path(tmp) / "local") == digest(Path(tmp) / "ray")
        n = sum(1 for _ in (Path(tmp) / "local" / "episodes").glob("*.npz"))
    print(f"{n} runs: local pool {local:.1f} s, Ray {ray:.1f} s, Ray / local {ray / local:.3f}x (goal 1.15)")
    print(f"records bit-identical: {same}; load after: {os.getloadavg()}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
