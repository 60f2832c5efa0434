"""Post-hoc analysis of a study: one table of runs, probes and per-episode arrays (on demand).

Sources: a study directory (:mod:`fly_g1_study.records` format) or bag directories / ``.mcap`` files
of single episodes (:mod:`fly_g1_study.bag_episode`). Either way the result is a :class:`StudyData`:
``rows`` (dicts with :data:`records.ROW_FIELDS`), ``probes`` (dicts ``run_id, step, kinds, delta``) and
``episode(run_id)`` returning the episode's arrays.

Per-episode extras, used when a row lacks them (formulas, dt = 1 / policy_hz):
    computed with :func:`fly_g1_study.metrics.extra_measures` (the runner's formulas: cost of
    transport sum |tau qdot| dt / (m g dx), action smoothness = mean squared per-call change of the 15
    policy-joint targets, yaw drift = final minus spawn yaw, wrapped).
"""

from __future__ import annotations

import csv
import functools
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_sim import typed_config
from fly_g1_study import metrics, records
from fly_g1_study.metrics import action_smoothness, cost_of_transport, yaw_drift
from fly_g1_study.schemas import AnalysisConfig

__all__ = ["action_smoothness", "cost_of_transport", "yaw_drift"]  # re-exported from .metrics
EXTRA_FIELDS = ("cost_of_transport", "action_smoothness", "yaw_drift")
BAG_FIELDS = ("complete", "incomplete", "interventions")
"""Row fields of bag episodes (:mod:`.bag_episode`): whether the bag holds the episode's end, why not, and
the interventions it recorded (``name@start-end``); absent from headless rows (complete, as planned)."""
CSV_FIELDS = (*records.ROW_FIELDS, "z_max_abs", "z_zero_fraction", *BAG_FIELDS)


class AnalysisError(RuntimeError):
    """Input that cannot be analysed (message names the path and the problem)."""


@dataclass
class StudyData:
    """Everything the figures and the report need from one study (or a set of bags)."""

    source: str
    """'study' or 'bags'."""
    root: Path
    rows: list[dict[str, Any]]
    probes: list[dict[str, Any]] = field(default_factory=list)
    protocol: dict[str, Any] = field(default_factory=dict)
    _arrays: dict[str, dict[str, np.ndarray]] = field(default_factory=dict, repr=False)

    def episode(self, run_id: str) -> dict[str, np.ndarray]:
        """Arrays of one run (loaded from ``episodes/<run_id>.npz`` on first use)."""
        if run_id not in self._arrays:
            if self.source != "study":
                raise AnalysisError(f"no episode arrays for run {run_id!r}")
            self._arrays[run_id] = records.load_episode(self.root / "episodes" / f"{run_id}.npz")
        return self._arrays[run_id]

    def has_episode(self, run_id: str) -> bool:
        if run_id in self._arrays:
            return True
        return self.source == "study" and (self.root / "episodes" / f"{run_id}.npz").is_file()

    def select(self, **match: Any) -> list[dict[str, Any]]:
        """Rows whose fields equal every given value (floats compared to 1e-9)."""
        out = []
        for row in self.rows:
            ok = True
            for key, want in match.items():
                got = row.get(key)
                if isinstance(want, float) and isinstance(got, int | float):
                    ok = ok and abs(float(got) - want) < 1e-9
                else:
                    ok = ok and got == want
            if ok:
                out.append(row)
        return out

    def finished(self, **match: Any) -> list[dict[str, Any]]:
        """:meth:`select` without the incomplete episodes (bag rows with ``complete`` False): what the
        success counts and their denominators are made of."""
        return [r for r in self.select(**match) if r.get("complete", True)]

    def find(self, **match: Any) -> dict[str, Any] | None:
        rows = self.select(**match)
        return rows[0] if rows else None


@functools.cache
def analysis_config() -> AnalysisConfig:
    """``config/analysis.yaml`` (cached)."""
    return typed_config.load("analysis")


# ------------------------------------------------------------------------------------------ per episode


@functools.cache
def robot_mass() -> float:
    """Mass (kg) of the contract robot (:func:`.metrics.robot_mass`, compiled once per process)."""
    return metrics.robot_mass()


def episode_extras(row: dict[str, Any], arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The :data:`EXTRA_FIELDS` from an episode's arrays (the runner's own :mod:`.metrics` formulas)."""
    dx = float(row.get("forward_displacement", np.nan))
    return metrics.extra_measures(arrays, dx, robot_mass(), float(analysis_config().policy_hz))


def z_summary(z: np.ndarray) -> dict[str, float]:
    """max |z| and the fraction of calls whose z is exactly zero; z (S, 128) or (S,) norms."""
    a = np.abs(np.asarray(z, dtype=np.float64))
    per_call = a.max(axis=1) if a.ndim == 2 else a
    if per_call.size == 0:
        return {"z_max_abs": float("nan"), "z_zero_fraction": float("nan"), "z_calls": 0}
    return {
        "z_max_abs": float(per_call.max()),
        "z_zero_fraction": float(np.mean(per_call == 0.0)),
        "z_calls": int(per_call.size),
    }


def episode_z(arrays: dict[str, np.ndarray]) -> np.ndarray | None:
    """The episode's z record: ``z`` (S, 128) if present, else ``z_norm`` (S,) (bags), else None."""
    if "z" in arrays:
        return arrays["z"]
    return arrays.get("z_norm")


# ------------------------------------------------------------------------------------------ loading


def _validate_row(row: dict[str, Any], where: str) -> None:
    missing = [
        k for k in ("run_id", "controller", "intervention", "terrain", "speed", "success") if k not in row
    ]
    if missing:
        raise AnalysisError(f"{where}: row {row.get('run_id', '?')} lacks fields {missing}")


def load_study_dir(root: Path) -> StudyData:
    """A study directory of ``fly-g1 study``: results.jsonl, probes.jsonl, episodes/, protocol.json."""
    results = root / "results.jsonl"
    if not results.is_file():
        raise AnalysisError(f"{root}: no results.jsonl (not a study directory)")
    try:
        rows = records.read_jsonl(results)
        probes = records.read_jsonl(root / "probes.jsonl")
    except records.RecordError as exc:
        raise AnalysisError(str(exc)) from exc
    for row in rows:
        _validate_row(row, str(results))
    protocol: dict[str, Any] = {}
    if (root / "protocol.json").is_file():
        try:
            protocol = json.loads((root / "protocol.json").read_text())
        except json.JSONDecodeError as exc:
            raise AnalysisError(f"{root / 'protocol.json'} is not JSON ({exc})") from exc
    return StudyData("study", root, rows, probes, protocol)


def load_bags(paths: Iterable[Path]) -> StudyData:
    """Bags of one or more episodes each, every episode converted to a row and its arrays (an episode
    that cannot be read is an error naming it)."""
    from fly_g1_study.bag_episode import read_bag_episodes

    rows, arrays = [], {}
    paths = list(paths)
    for path in paths:
        for episode in read_bag_episodes(path):
            if isinstance(episode, Exception):
                raise episode
            row, arr = episode
            if any(r["run_id"] == row["run_id"] for r in rows):
                row["run_id"] = f"{row['run_id']}#{len(rows)}"
            rows.append(row)
            arrays[row["run_id"]] = arr
    root = paths[0].parent if paths else Path(".")
    return StudyData("bags", root, rows, [], {}, arrays)


def load(paths: Iterable[str | Path]) -> StudyData:
    """One study directory, or any number of bags; rows completed with :func:`complete_rows`."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise AnalysisError("nothing to analyse: give a study directory or bags")
    for p in paths:
        if not p.exists():
            raise AnalysisError(f"{p} does not exist")
    if len(paths) == 1 and (paths[0] / "results.jsonl").is_file():
        data = load_study_dir(paths[0])
    elif any((p / "results.jsonl").is_file() for p in paths):
        raise AnalysisError("give one study directory, or bags only (not both)")
    else:
        data = load_bags(paths)
    complete_rows(data)
    return data


def complete_rows(data: StudyData) -> None:
    """Fill missing extras (cost of transport, smoothness, yaw drift) and the z summary of t_graph runs."""
    for row in data.rows:
        need_extras = any(k not in row for k in EXTRA_FIELDS)
        is_graph = row["controller"] == "t_graph"
        if not (need_extras or is_graph) or not data.has_episode(row["run_id"]):
            continue
        arrays = data.episode(row["run_id"])
        if need_extras:
            for key, value in episode_extras(row, arrays).items():
                row.setdefault(key, value)
        z = episode_z(arrays) if is_graph else None
        if z is not None:
            s = z_summary(z)
            row["z_max_abs"], row["z_zero_fraction"], row["z_calls"] = (
                s["z_max_abs"],
                s["z_zero_fraction"],
                s["z_calls"],
            )


# ------------------------------------------------------------------------------------------ tables


def condition_table(data: StudyData) -> list[dict[str, Any]]:
    """Terrain x speed rows in the paper's format: t_graph successes / n, median dx and E_v, reference
    successes / n (intact runs only), plus reset successes / n."""
    from fly_g1_sim.terrain import terrain_names

    speeds = sorted({float(r["speed"]) for r in data.rows})
    out = []
    for terrain in terrain_names():
        for v in speeds:
            g = data.finished(controller="t_graph", intervention="intact", terrain=terrain, speed=v)
            ref = data.finished(controller="reference", terrain=terrain, speed=v)
            rst = data.finished(controller="t_graph", intervention="reset", terrain=terrain, speed=v)
            if not (g or ref or rst):
                continue
            out.append(
                {
                    "terrain": terrain,
                    "speed": v,
                    "t_graph_success": sum(bool(r["success"]) for r in g),
                    "t_graph_n": len(g),
                    "median_dx": _median([r.get("forward_displacement") for r in g]),
                    "median_ev": _median([r.get("velocity_rmse") for r in g]),
                    "reference_success": sum(bool(r["success"]) for r in ref),
                    "reference_n": len(ref),
                    "reset_success": sum(bool(r["success"]) for r in rst),
                    "reset_n": len(rst),
                }
            )
    return out


COUNTED_CONTROLLERS = ("t_graph", "reference")
"""The controllers of the study's tables and macros; runs of any other are counted under their own name
(:func:`controller_counts`) and named by :func:`uncounted_controllers`."""


def controller_counts(data: StudyData) -> list[dict[str, Any]]:
    """``{"controller", "intervention", "successes", "runs"}`` per controller and intervention over the
    finished runs of every controller in ``data``, also those outside :data:`COUNTED_CONTROLLERS`."""
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for r in data.finished():
        key = (str(r["controller"]), str(r["intervention"]))
        item = out.setdefault(key, {"controller": key[0], "intervention": key[1], "successes": 0, "runs": 0})
        item["runs"] += 1
        item["successes"] += int(bool(r["success"]))
    return [out[k] for k in sorted(out)]


def uncounted_controllers(data: StudyData) -> dict[str, list[str]]:
    """Controller -> run ids of the runs whose controller is not one of :data:`COUNTED_CONTROLLERS`: in no
    table, macro or success count of the study, only in :func:`controller_counts`."""
    out: dict[str, list[str]] = {}
    for r in data.rows:
        if r["controller"] not in COUNTED_CONTROLLERS:
            out.setdefault(str(r["controller"]), []).append(str(r["run_id"]))
    return out


def uncounted_warnings(data: StudyData) -> list[str]:
    """One warning line per controller of :func:`uncounted_controllers`, saying whether the name is a
    controller kind at all (:data:`fly_g1_policy.controllers.CONTROLLERS`)."""
    from fly_g1_policy.controllers import CONTROLLERS

    lines = []
    for name, runs in uncounted_controllers(data).items():
        what = (
            "a controller kind"
            if name in CONTROLLERS
            else f"an unknown controller (kinds: {', '.join(CONTROLLERS)})"
        )
        shown = ", ".join(runs[:3]) + (f", ... ({len(runs)} runs)" if len(runs) > 3 else "")
        lines.append(
            f"controller {name!r} of {shown} is {what}, not one the study counts "
            f"({', '.join(COUNTED_CONTROLLERS)}): in no table or macro, counted under its own name"
        )
    return lines


def _median(values: Iterable[Any]) -> float:
    v = [float(x) for x in values if x is not None and np.isfinite(float(x))]
    return float(np.median(v)) if v else float("nan")


def probe_deltas(data: StudyData, kind: str, min_step: int = 0) -> np.ndarray:
    """(K,) Delta of one substitution over all probe states with step >= ``min_step``."""
    out = []
    for p in data.probes:
        kinds = list(p.get("kinds", []))
        if kind in kinds and int(p.get("step", 0)) >= min_step:
            out.append(float(p["delta"][kinds.index(kind)]))
    return np.asarray(out, dtype=np.float64)


def reset_fall_times(data: StudyData) -> np.ndarray:
    """(n,) termination times (s) of the terminated reset runs."""
    t = [r.get("termination_time") for r in data.select(intervention="reset")]
    return np.asarray([float(x) for x in t if x is not None], dtype=np.float64)


def _csv_value(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not np.isfinite(v) else f"{v:.6g}"
    if isinstance(v, list):
        return " ".join(str(x) for x in v)
    return v


def write_tables(data: StudyData, out_dir: Path, summary: dict[str, Any]) -> list[Path]:
    """results.csv, probes.csv, conditions.csv and summary.json under ``out_dir``; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    path = out_dir / "results.csv"
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for row in data.rows:
            w.writerow({k: _csv_value(row.get(k)) for k in CSV_FIELDS})
    written.append(path)
    kinds = list(analysis_config().probe_kinds)
    path = out_dir / "probes.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run_id", "step", *kinds])
        for p in data.probes:
            pk = list(p.get("kinds", []))
            w.writerow(
                [
                    p["run_id"],
                    p["step"],
                    *[_csv_value(float(p["delta"][pk.index(k)])) if k in pk else "" for k in kinds],
                ]
            )
    written.append(path)
    table = condition_table(data)
    path = out_dir / "conditions.csv"
    with path.open("w", newline="") as fh:
        fields = list(table[0]) if table else ["terrain", "speed"]
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for row in table:
            w.writerow({k: _csv_value(v) for k, v in row.items()})
    written.append(path)
    path = out_dir / "summary.json"
    path.write_text(json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n")
    written.append(path)
    return written


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj
