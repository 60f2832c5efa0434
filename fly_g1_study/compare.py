"""Two study directories of the same planned runs (e.g. the headless and the ROS-graph back end) side by
side: timing of each, and whether their rows and probe lines agree.

Pure functions of the records of :mod:`fly_g1_study.records` (no ROS, no simulation).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from fly_g1_study.records import read_jsonl

# row keys that both back ends must reproduce exactly (the lockstep graph is bit-identical to headless)
EXACT_KEYS = (
    "success",
    "terminated",
    "termination_type",
    "steps",
    "forward_displacement",
    "lateral_displacement",
)
# derived measures, recomputed from arrays that went through a bag: equal up to float rounding
CLOSE_KEYS = ("velocity_rmse", "cost_of_transport", "action_smoothness", "yaw_drift")
GROUPS = (("t_graph", "intact"), ("reference", "intact"), ("t_graph", "reset"))


def timing(rows: list[dict[str, Any]], policy_hz: float = 50.0) -> dict[str, Any]:
    """Runs, policy calls, simulated seconds (calls / ``policy_hz``), summed per-run wall seconds and their
    real-time factor (simulated / wall), probe states, and runs that needed more than one attempt."""
    calls = sum(int(r["steps"]) for r in rows)
    wall = sum(float(r["wall_s"]) for r in rows if r.get("wall_s") is not None)
    sim = calls / policy_hz
    return {
        "runs": len(rows),
        "calls": calls,
        "sim_s": sim,
        "run_wall_s": wall,
        "run_rtf": sim / wall if wall > 0 else math.nan,
        "probes": sum(int(r.get("probes", 0)) for r in rows),
        "retried": sum(1 for r in rows if int(r.get("attempts", 1)) > 1),
    }


def successes(rows: list[dict[str, Any]]) -> dict[str, tuple[int, int]]:
    """(successes, runs) per ``controller/intervention`` group present in ``rows``."""
    out = {}
    for controller, intervention in GROUPS:
        sel = [r for r in rows if r["controller"] == controller and r["intervention"] == intervention]
        if sel:
            out[f"{controller}/{intervention}"] = (sum(bool(r["success"]) for r in sel), len(sel))
    return out


def compare_rows(a: list[dict[str, Any]], b: list[dict[str, Any]], rel_tol: float = 1e-9) -> dict[str, Any]:
    """Runs of both lists, and the run ids whose :data:`EXACT_KEYS` differ or whose :data:`CLOSE_KEYS`
    differ by more than ``rel_tol`` (relative; 1e-12 absolute near 0); ``only_a`` / ``only_b``: unmatched."""
    ra, rb = {r["run_id"]: r for r in a}, {r["run_id"]: r for r in b}
    both = sorted(set(ra) & set(rb))
    exact = [k for k in both if any(ra[k][f] != rb[k][f] for f in EXACT_KEYS)]

    def close(x: Any, y: Any) -> bool:
        if x is None or y is None:
            return x is None and y is None
        return math.isclose(float(x), float(y), rel_tol=rel_tol, abs_tol=1e-12)

    near = [k for k in both if not all(close(ra[k].get(f), rb[k].get(f)) for f in CLOSE_KEYS)]
    return {
        "matched": len(both),
        "exact_differ": exact,
        "close_differ": near,
        "only_a": sorted(set(ra) - set(rb)),
        "only_b": sorted(set(rb) - set(ra)),
    }


def compare_probes(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> dict[str, Any]:
    """Probe lines keyed by (run_id, step): counts, keys present in one only, lines whose kinds differ, the
    largest |Delta_a - Delta_b| over the common lines, and how many common lines are identical."""
    pa = {(p["run_id"], int(p["step"])): p for p in a}
    pb = {(p["run_id"], int(p["step"])): p for p in b}
    both = sorted(set(pa) & set(pb))
    kinds = [k for k in both if pa[k]["kinds"] != pb[k]["kinds"]]
    worst = 0.0
    for k in both:
        if k not in kinds:
            worst = max(worst, *(abs(x - y) for x, y in zip(pa[k]["delta"], pb[k]["delta"], strict=True)))
    return {
        "lines_a": len(pa),
        "lines_b": len(pb),
        "only_a": sorted(set(pa) - set(pb)),
        "only_b": sorted(set(pb) - set(pa)),
        "kinds_differ": kinds,
        "max_abs_delta_diff": worst,
        "identical": sum(1 for k in both if pa[k] == pb[k]),
    }


def compare_dirs(a: Path, b: Path) -> dict[str, Any]:
    """:func:`compare_rows` and :func:`compare_probes` of two study directories."""
    return {
        "rows": compare_rows(read_jsonl(a / "results.jsonl"), read_jsonl(b / "results.jsonl")),
        "probes": compare_probes(read_jsonl(a / "probes.jsonl"), read_jsonl(b / "probes.jsonl")),
    }
