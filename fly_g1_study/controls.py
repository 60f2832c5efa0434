"""The resource-matched controls (``fly-g1 controls``, docs/controls.md): train, pick, evaluate each unit.

Per unit ``<arm>_s<k>`` (:mod:`fly_g1_study.controls_plan`), each stage resumable and skipped when done:

1. **train**: ``python -m fly_g1_policy.train`` on the unit's variant config in ``<runs_dir>/<unit>/`` (a
   child process; its CPU time, workers included, is added to ``cpu.json``). The config's
   ``snapshot_every`` exports the learning-curve checkpoints ``snapshots/it_<i>.onnx``.
2. **validate**: every snapshot on the validation suite (``curve.json``: successes and mean progress
   against the samples collected up to it); the best (successes, then progress; a tie goes to the later
   snapshot) is the unit's pick, copied to ``<models_dir>/<unit>.onnx`` with its provenance.
3. **evaluate**: the pick under the study's protocol (``study_config``: 63 conditions, h = 0 before every
   call, probes) in ``<output>/<unit>/study`` and on ``unseen`` seeds of each random terrain.
4. **summarise**: ``<models_dir>/<unit>.summary.json``: training counts and CPU time (and the validate and
   evaluate stages' in ``eval_cpu.json``), the curve, the pick and the evaluation (per-condition values
   kept, so the report's intervals pool seeds and conditions).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_study.controls_plan import Unit, resolve, run_dir, write_variant
from fly_g1_study.schemas import ControlsConfig

STAGES: tuple[str, ...] = ("train", "validate", "evaluate", "summarise")
"""The stages of a unit, in order."""


class ControlsError(RuntimeError):
    """A stage that cannot run (a failed training process, no snapshot to pick from)."""


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return float(r.ru_utime + r.ru_stime)


def _own_and_children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return float(r.ru_utime + r.ru_stime) + _children_cpu_s()


def _add_eval_cpu(cfg: ControlsConfig, unit: Unit, stage: str, cpu_s: float) -> None:
    """Add a validate / evaluate stage's CPU time (this process and its worker pools) to
    ``<runs_dir>/<unit>/eval_cpu.json``."""
    path = run_dir(cfg, unit) / "eval_cpu.json"
    blob = _read_json(path, {})
    blob[stage] = float(blob.get(stage, 0.0)) + cpu_s
    _write_json(path, blob)


def _read_json(path: Path, default: Any) -> Any:
    return json.loads(path.read_text()) if path.is_file() else default


def _write_json(path: Path, blob: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(blob, indent=1, sort_keys=True) + "\n")
    tmp.replace(path)


def training_done(cfg: ControlsConfig, unit: Unit) -> bool:
    """Whether the unit's run has reached its config's iterations (its state says so)."""
    import torch

    from fly_g1_policy.schemas import TrainConfig
    from fly_g1_sim.typed_config import load

    state = run_dir(cfg, unit) / "state.pt"
    if not state.is_file():
        return False
    want = int(load(run_dir(cfg, unit) / "config.yaml", TrainConfig).iterations)
    return int(torch.load(state, map_location="cpu", weights_only=False)["state"]["iteration"]) >= want


def train(cfg: ControlsConfig, unit: Unit, progress: bool = True) -> dict[str, Any]:
    """Stage 1: run (or resume) the unit's distillation; returns the accumulated ``cpu.json``."""
    rdir = run_dir(cfg, unit)
    config = write_variant(cfg, unit)
    cpu_path = rdir / "cpu.json"
    cpu = _read_json(cpu_path, {"cpu_s": 0.0, "wall_s": 0.0, "launches": 0})
    if training_done(cfg, unit):
        return cpu
    cmd = [sys.executable, "-m", "fly_g1_policy.train", "--config", str(config), "--out", str(rdir),
           "--which", "last"] + ([] if progress else ["--no-progress"])  # fmt: skip
    # The learner's OpenMP threads sleep at a barrier instead of spinning: a spinning thread stalls the
    # learning (minutes per iteration) whenever another process takes one of the cores; same results.
    env = {**os.environ, "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "PASSIVE")}
    before, t0 = _children_cpu_s(), time.perf_counter()
    with open(rdir / "train.out", "a") as log:
        proc = subprocess.run(cmd, stdout=log, stderr=None if progress else log, check=False, env=env)
    cpu = {
        "cpu_s": cpu["cpu_s"] + _children_cpu_s() - before,
        "wall_s": cpu["wall_s"] + time.perf_counter() - t0,
        "launches": cpu["launches"] + 1,
        "measured": "utime + stime of the trainer and its workers (getrusage RUSAGE_CHILDREN)",
    }
    _write_json(cpu_path, cpu)
    if proc.returncode != 0:
        raise ControlsError(
            f"{unit.unit_id}: training exited with {proc.returncode} (see {rdir / 'train.out'})"
        )
    if not training_done(cfg, unit):
        raise ControlsError(
            f"{unit.unit_id}: training stopped before its iterations (interrupted, or its max_wall_hours); "
            "the same command resumes it"
        )
    return cpu


def _samples_at(log_csv: Path) -> dict[int, int]:
    """Iteration count after a row -> samples collected by then (from the run's log.csv)."""
    out: dict[int, int] = {}
    with open(log_csv) as f:
        for row in csv.DictReader(f):
            out[int(row["iteration"]) + 1] = int(float(row["samples_collected"]))
    return out


def validate(cfg: ControlsConfig, unit: Unit, progress: bool = True) -> list[dict[str, Any]]:
    """Stage 2: validation successes of every snapshot (``curve.json``, extended when snapshots are added)
    and the pick copied to ``<models_dir>/<unit>.onnx``."""
    from fly_g1_policy.rl.evaluate import run_conditions
    from fly_g1_policy.rl.select import validation_conditions
    from fly_g1_policy.schemas import ValidationConfig
    from fly_g1_policy.train.run import copy_export
    from fly_g1_sim.typed_config import load

    rdir = run_dir(cfg, unit)
    snaps = sorted((rdir / "snapshots").glob("it_*.onnx"))
    if not snaps:
        raise ControlsError(f"{unit.unit_id}: no snapshot in {rdir / 'snapshots'} to validate")
    conds = validation_conditions(load(cfg.validation_config, ValidationConfig), cfg.validation_config)
    samples = _samples_at(rdir / "log.csv")
    curve_path = rdir / "curve.json"
    curve = {row["snapshot"]: row for row in _read_json(curve_path, [])}
    for snap in snaps:
        sha = hashlib.sha256(snap.read_bytes()).hexdigest()
        if snap.name in curve and curve[snap.name]["sha256"] == sha:
            continue
        rows = run_conditions(str(snap), "t_graph", "contract", conds, max(1, int(cfg.workers)),
                              f"validate {unit.unit_id} {snap.stem}", progress)  # fmt: skip
        iteration = int(snap.stem.split("_")[1])
        prog = [min(1.0, r["forward_displacement"] / r["required_displacement"]) for r in rows]
        curve[snap.name] = {
            "snapshot": snap.name,
            "sha256": sha,
            "iteration": iteration,
            "samples_collected": samples.get(iteration),
            "successes": sum(bool(r["success"]) for r in rows),
            "episodes": len(rows),
            "mean_progress": float(np.mean(prog)),
            "per_terrain": _per_terrain(rows),
        }
        _write_json(curve_path, sorted(curve.values(), key=lambda r: r["iteration"]))
    ordered = sorted(curve.values(), key=lambda r: r["iteration"])
    pick = max(ordered, key=lambda r: (r["successes"], r["mean_progress"], r["iteration"]))
    dst = resolve(cfg.models_dir) / f"{unit.unit_id}.onnx"
    copy_export(rdir / "snapshots" / pick["snapshot"], dst)
    return ordered


def _per_terrain(rows: list[dict[str, Any]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rows:
        out[r["terrain"]] = out.get(r["terrain"], 0) + bool(r["success"])
    return out


def evaluate(cfg: ControlsConfig, unit: Unit, progress: bool = True) -> Path:
    """Stage 3: the pick under the study's protocol and on unseen seeds; returns the evaluation folder."""
    from fly_g1_policy.rl.evaluate import FIRST_UNSEEN_SEED, conditions, run_conditions
    from fly_g1_sim.typed_config import load, replace
    from fly_g1_study.headless import run_headless
    from fly_g1_study.protocol import build_protocol, plan_runs, write_protocol
    from fly_g1_study.schemas import StudyConfig

    ckpt = resolve(cfg.models_dir) / f"{unit.unit_id}.onnx"
    if not ckpt.is_file():
        raise ControlsError(f"{unit.unit_id}: {ckpt} does not exist (run the validate stage first)")
    out = resolve(cfg.output) / unit.unit_id
    sha = hashlib.sha256(ckpt.read_bytes()).hexdigest()
    done = _read_json(out / "evaluated.json", {})
    if done.get("sha256") == sha:
        return out
    study = out / "study"
    if study.exists():
        shutil.rmtree(study)
    scfg = load(cfg.study_config, StudyConfig)
    scfg = replace(scfg, controllers={**scfg.controllers, "t_graph": str(ckpt)})
    runs = [r for r in plan_runs(scfg) if cfg.study_only in r.run_id]
    if not runs:
        raise ControlsError(f"study_only '{cfg.study_only}' matches no planned run of {cfg.study_config}")
    write_protocol(study, build_protocol(scfg, plan_runs(scfg), "headless"))
    run_headless(runs, study, scfg.controllers, float(scfg.probes.depth_value), int(cfg.workers), progress)
    unseen = [c for c in conditions(int(cfg.unseen), FIRST_UNSEEN_SEED) if c[1] is not None]
    rows = (
        run_conditions(
            str(ckpt),
            "t_graph",
            "contract",
            unseen,
            max(1, int(cfg.workers)),
            f"unseen seeds {unit.unit_id}",
            progress,
        )
        if unseen
        else []
    )
    _write_json(out / "unseen.json", rows)
    _write_json(out / "evaluated.json", {"sha256": sha, "checkpoint": str(ckpt)})
    return out


def summarise(cfg: ControlsConfig, unit: Unit) -> dict[str, Any]:
    """Stage 4: ``<models_dir>/<unit>.summary.json`` from the run, its curve and its evaluation."""
    import torch

    from fly_g1_sim.robot import robot_params
    from fly_g1_study.analysis import load_study_dir, probe_deltas, reset_fall_times
    from fly_g1_study.summary import headline

    policy_hz = float(robot_params().policy_hz)
    rdir = run_dir(cfg, unit)
    out = resolve(cfg.output) / unit.unit_id
    ckpt = resolve(cfg.models_dir) / f"{unit.unit_id}.onnx"
    state = torch.load(rdir / "state.pt", map_location="cpu", weights_only=False)["state"]
    data = load_study_dir(out / "study")
    intact = data.finished(controller="t_graph", intervention="intact")
    flat = [r for r in intact if r["terrain"] == "flat"]
    unseen = _read_json(out / "unseen.json", [])
    curve = _read_json(rdir / "curve.json", [])
    pick = json.loads(ckpt.with_name(ckpt.stem + ".provenance.json").read_text())["exported"]
    blob = {
        "unit": unit.unit_id,
        "arm": unit.arm.name,
        "label": unit.arm.label,
        "seed": unit.seed,
        "checkpoint": {
            "file": ckpt.name,
            "sha256": hashlib.sha256(ckpt.read_bytes()).hexdigest(),
            "iteration": int(pick["iteration"]),
        },
        "training": {
            "iterations": int(state["iteration"]),
            "samples_collected": int(state["samples_collected"]),
            "samples_trained": int(state["samples_trained"]),
            "gradient_steps": int(state["gradient_steps"]),
            "wall_s": float(state["wall_total_s"]),
            **_read_json(rdir / "cpu.json", {}),
        },
        "evaluation_cpu_s": _read_json(rdir / "eval_cpu.json", {}),
        "loss": [[int(r["samples_collected"]), float(r["loss"])] for r in state["log"]],
        "curve": [
            {k: r[k] for k in ("iteration", "samples_collected", "successes", "episodes", "mean_progress")}
            for r in curve
        ],
        "study": {
            "headline": headline(data),
            "success": {f"{r['terrain']}|{r['speed']}|{r['yaw_offset']}": bool(r["success"]) for r in intact},
            "flat_ev": [[float(r["speed"]), float(r["velocity_rmse"])] for r in flat],
            "survival_s": [int(r["steps"]) / policy_hz for r in intact],
            "progress": [min(1.0, r["forward_displacement"] / r["required_displacement"]) for r in intact],
            "reset_fall_s": reset_fall_times(data).tolist(),
            "reset_runs": len(data.finished(controller="t_graph", intervention="reset")),
            "hv_delta": probe_deltas(data, "zero_motor_state", min_step=1).tolist(),
            "prop_delta": probe_deltas(data, "zero_input").tolist(),
        },
        "unseen": {"successes": sum(bool(r["success"]) for r in unseen), "episodes": len(unseen)},
    }
    _write_json(resolve(cfg.models_dir) / f"{unit.unit_id}.summary.json", blob)
    return blob


def run_unit(
    cfg: ControlsConfig, unit: Unit, stages: tuple[str, ...] = STAGES, progress: bool = True
) -> None:
    """The given stages of one unit, in order."""
    unknown = sorted(set(stages) - set(STAGES))
    if unknown:
        raise ValueError(f"unknown stages {unknown} (known: {list(STAGES)})")
    for stage in STAGES:
        if stage not in stages:
            continue
        if stage == "train":
            train(cfg, unit, progress)
        elif stage in ("validate", "evaluate"):
            before = _own_and_children_cpu_s()
            (validate if stage == "validate" else evaluate)(cfg, unit, progress)
            _add_eval_cpu(cfg, unit, stage, _own_and_children_cpu_s() - before)
        else:
            summarise(cfg, unit)
