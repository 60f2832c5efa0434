#!/usr/bin/env python3
"""Print the float64-vs-ONNX Runtime errors of the shipped models, labelled with the commit.

    python scripts/check_models.py [--t-graph models/t_graph.onnx] [--r1 models/r1.onnx]

Exit status 1 when an error exceeds its tolerance (see fly_g1_policy.model_check). The figure in
docs/measurements.md is this command's output.
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def commit() -> str:
    """Short commit of the checkout, with ``-dirty`` when models/ or the code differ from it."""
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "diff", "--quiet", "HEAD", "--"], check=False
        ).returncode
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("-dirty" if dirty else "")


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def main(argv: list[str] | None = None) -> int:
    from fly_g1_policy.model_check import R1_TOLERANCE, r1_errors, t_graph_errors, t_graph_tolerance

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--t-graph", default=str(ROOT / "models" / "t_graph.onnx"))
    p.add_argument("--r1", default=str(ROOT / "models" / "r1.onnx"))
    args = p.parse_args(argv)
    ok = True
    print(f"commit {commit()}")
    tg, tol = t_graph_errors(args.t_graph), t_graph_tolerance()
    worst = max(tg["max_err_h"], tg["max_err_a"])
    ok &= worst <= tol
    print(
        f"t_graph {Path(args.t_graph).name} (sha256 {digest(Path(args.t_graph))}): float64 vs ONNX Runtime "
        f"max error h {tg['max_err_h']:.2g}, a {tg['max_err_a']:.2g}, beta {tg['max_err_beta']:.2g}, "
        f"z {tg['max_err_z']:.2g} over {int(tg['n_calls'])} calls (tolerance {tol:g})"
    )
    r1 = r1_errors(args.r1)
    ok &= r1["max_err_a"] <= R1_TOLERANCE
    print(
        f"r1 {Path(args.r1).name} (sha256 {digest(Path(args.r1))}): float64 torch vs ONNX Runtime max error "
        f"a {r1['max_err_a']:.2g} over {int(r1['samples'])} inputs (tolerance {R1_TOLERANCE:g})"
    )
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
