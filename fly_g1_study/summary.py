"""Headline numbers of a study, named after the paper's macros, and their comparison with the paper.

Definitions (intact = intervention "intact"; only complete runs count: a bag that ends before its episode,
``complete`` False, is in no success count nor denominator):
    GraphSuccess         successes of intact t_graph runs (paper: / 63)
    TeacherSuccess       successes of reference runs (/ 63)
    ResetSuccess         successes of t_graph reset runs (/ 21)
    GraphNominalSuccess  successes of intact t_graph runs at yaw 0 (/ 21)
    ProbeCount           probe states (lines of probes.jsonl)
    GraphSteps           total policy calls of the intact t_graph runs
    ResetFallMin/Max/Median  termination_time (s) of the reset runs
    HVDeltaMedian        median Delta of zero_motor_state over probe states with step > 0
    HVDeltaMax           max Delta of zero_motor_state over all probe states
    PropDeltaMedian      median Delta of zero_input over all probe states
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fly_g1_sim.typed_config import load
from fly_g1_study.analysis import (
    StudyData,
    controller_counts,
    probe_deltas,
    reset_fall_times,
    uncounted_controllers,
)
from fly_g1_study.schemas import PaperValuesConfig

MACROS = (
    "GraphSuccess",
    "TeacherSuccess",
    "ResetSuccess",
    "GraphNominalSuccess",
    "ProbeCount",
    "GraphSteps",
    "ResetFallMin",
    "ResetFallMax",
    "ResetFallMedian",
    "HVDeltaMedian",
    "HVDeltaMax",
    "PropDeltaMedian",
)


def _stat(values: np.ndarray, fn: Any) -> float:
    return float(fn(values)) if values.size else float("nan")


def headline(data: StudyData) -> dict[str, float | int]:
    """The macros of :data:`MACROS` computed from ``data`` (NaN where there is nothing to compute)."""
    graph = data.finished(controller="t_graph", intervention="intact")
    reset = data.finished(controller="t_graph", intervention="reset")
    ref = data.finished(controller="reference")
    nominal = [r for r in graph if abs(float(r["yaw_offset"])) < 1e-9]
    falls = reset_fall_times(data)
    hv = probe_deltas(data, "zero_motor_state")
    hv_late = probe_deltas(data, "zero_motor_state", min_step=1)
    prop = probe_deltas(data, "zero_input")
    return {
        "GraphSuccess": sum(bool(r["success"]) for r in graph),
        "TeacherSuccess": sum(bool(r["success"]) for r in ref),
        "ResetSuccess": sum(bool(r["success"]) for r in reset),
        "GraphNominalSuccess": sum(bool(r["success"]) for r in nominal),
        "ProbeCount": len(data.probes),
        "GraphSteps": sum(int(r.get("steps", 0)) for r in graph),
        "ResetFallMin": _stat(falls, np.min),
        "ResetFallMax": _stat(falls, np.max),
        "ResetFallMedian": _stat(falls, np.median),
        "HVDeltaMedian": _stat(hv_late, np.median),
        "HVDeltaMax": _stat(hv, np.max),
        "PropDeltaMedian": _stat(prop, np.median),
    }


def run_counts(data: StudyData) -> dict[str, int]:
    """Number of finished runs per group (denominators of the success counts)."""
    graph = data.finished(controller="t_graph", intervention="intact")
    return {
        "GraphSuccess": len(graph),
        "TeacherSuccess": len(data.finished(controller="reference")),
        "ResetSuccess": len(data.finished(controller="t_graph", intervention="reset")),
        "GraphNominalSuccess": sum(abs(float(r["yaw_offset"])) < 1e-9 for r in graph),
    }


def z_overall(data: StudyData) -> dict[str, float]:
    """Logged z over all intact t_graph calls: max |z| and the fraction of calls with z == 0."""
    rows = [r for r in data.select(controller="t_graph", intervention="intact") if "z_calls" in r]
    calls = sum(int(r["z_calls"]) for r in rows)
    if not calls:
        return {"z_max_abs": float("nan"), "z_zero_fraction": float("nan"), "z_calls": 0, "z_episodes": 0}
    zero = sum(float(r["z_zero_fraction"]) * int(r["z_calls"]) for r in rows)
    return {
        "z_max_abs": max(float(r["z_max_abs"]) for r in rows),
        "z_zero_fraction": zero / calls,
        "z_calls": calls,
        "z_episodes": len(rows),
    }


def paper_values() -> PaperValuesConfig:
    """``config/paper_values.yaml``: macros, conditions (list of rows) and the source."""
    return load("paper_values")


def compare(values: dict[str, Any], paper: PaperValuesConfig | None = None) -> list[dict[str, Any]]:
    """One row per macro: name, reproduced value, the paper's value."""
    macros = (paper or paper_values()).macros
    return [{"name": k, "value": values.get(k), "paper": macros.get(k)} for k in MACROS]


def build_summary(data: StudyData) -> dict[str, Any]:
    """Everything ``summary.json`` holds: headline macros, denominators, successes / runs per controller
    and intervention (``controllers``, every controller; ``uncounted``: those outside the macros), z, and
    the comparison."""
    values = headline(data)
    return {
        "source": data.source,
        "root": str(data.root),
        "runs": len(data.rows),
        "headline": values,
        "denominators": run_counts(data),
        "controllers": controller_counts(data),
        "uncounted": uncounted_controllers(data),
        "z": z_overall(data),
        "paper_comparison": compare(values),
    }
