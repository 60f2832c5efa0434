"""The perturbation sweep (``fly-g1 sweep CONFIG``): controllers x terrains (fixed and random seeds) x
speeds x yaw offsets x perturbation levels, one perturbation kind varied at a time plus the unperturbed
baseline.

Every run is one :func:`fly_g1_sim.runner.run_episode` with a :class:`~fly_g1_sim.perturbation.Perturbation`
(the simulator applies it) in the study's worker processes (:mod:`fly_g1_study.headless`: the same worker
set-up and controller cache) on the study's executors: the local process pool
(:func:`~fly_g1_study.headless.map_local`) or Ray (:func:`~fly_g1_study.ray_executor.map_ray`). A run's
row is appended to ``results.jsonl`` as it finishes (in the driver); a resumed sweep skips every run with a
row. ``plan.json`` (written first) holds the planned runs and checkpoint hashes; a resumed sweep must plan
the same. Results (table, figures, report) are written by :mod:`fly_g1_study.sweep_results`.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import time
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_sim.config import ConfigError, git_commit
from fly_g1_sim.perturbation import Perturbation
from fly_g1_sim.typed_config import to_dict
from fly_g1_study.records import append_jsonl, resume_rows
from fly_g1_study.schemas import SweepConfig

KINDS: tuple[str, ...] = (
    "push_impulse",
    "payload_mass",
    "friction_scale",
    "motor_strength",
    "obs_noise_std",
    "obs_latency",
)
"""Perturbation kinds a sweep varies (fields of Perturbation), in the order of its plan."""
BASELINE = "none"
"""Kind of the unperturbed runs."""
MAX_MODELS = 8
"""Compiled terrain models (and terrain instances) a sweep worker keeps."""
UNITS: dict[str, str] = {
    "push_impulse": "N s",
    "payload_mass": "kg",
    "friction_scale": "x nominal",
    "motor_strength": "x nominal",
    "obs_noise_std": "p units",
    "obs_latency": "calls",
}


@dataclass(frozen=True)
class SweepRun:
    """One planned episode of a sweep."""

    run_id: str
    controller: str
    terrain: str
    terrain_seed: int
    """0 = the evaluation instance."""
    speed: float
    """m/s."""
    yaw_offset: float
    """rad."""
    kind: str
    """A perturbation kind of :data:`KINDS` or :data:`BASELINE`."""
    level: float
    """The kind's value (in :data:`UNITS`); the kind's default for the baseline."""
    repeat: int
    seed: int
    """Episode seed (observation noise), from the run id and the sweep's seed."""
    perturbation: Perturbation


def random_terrain_seeds(name: str, count: int, seed: int) -> list[int]:
    """``count`` terrain seeds in [1, 2**31) drawn for terrain ``name`` from the sweep's ``seed``."""
    if count <= 0:
        return []
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode())])
    return [int(s) for s in rng.integers(1, 2**31, size=count)]


def _episode_seed(run_id: str, seed: int) -> int:
    return int(zlib.crc32(f"{seed}:{run_id}".encode()))


def plan_sweep(cfg: SweepConfig) -> list[SweepRun]:
    """Every run of ``cfg`` in a fixed order: controller, terrain, seed, speed, yaw, kind, level, push
    direction, repeat. ValueError when a level is no valid perturbation."""
    pert = cfg.perturbations
    push = pert.push
    levels: list[tuple[str, float, Perturbation, str]] = []
    if cfg.baseline:
        levels.append((BASELINE, 0.0, Perturbation(), BASELINE))
    for kind in KINDS:
        for value in getattr(pert, kind):
            if kind == "push_impulse":
                for d in push.directions:
                    p = Perturbation(
                        push_impulse=value, push_direction=d, push_time=push.time, push_duration=push.duration
                    )
                    levels.append((kind, float(value), p, f"{kind}={value:g}@{d:+.2f}"))
            else:
                levels.append((kind, float(value), Perturbation(**{kind: value}), f"{kind}={value:g}"))
    runs: list[SweepRun] = []
    for controller in cfg.controllers:
        for terrain in cfg.terrains:
            seeds = [*terrain.seeds, *random_terrain_seeds(terrain.name, terrain.random_seeds, cfg.seed)]
            for tseed in seeds:
                for speed in cfg.speeds:
                    for yaw in cfg.yaw_offsets:
                        for kind, level, p, tag in levels:
                            for rep in range(cfg.repeats):
                                rid = (
                                    f"{controller}-{terrain.name}-s{tseed}-{float(speed):g}-{float(yaw):+.2f}"
                                    f"-{tag}-r{rep}"
                                )
                                runs.append(
                                    SweepRun(
                                        rid, controller, terrain.name, int(tseed), float(speed), float(yaw),
                                        kind, level, rep, _episode_seed(rid, cfg.seed), p,
                                    )
                                )  # fmt: skip
    ids = [r.run_id for r in runs]
    if len(set(ids)) != len(ids):
        raise ConfigError("the sweep plans two runs with one id (repeated seeds, speeds or levels?)")
    return runs


def write_plan(out: Path, cfg: SweepConfig, runs: list[SweepRun]) -> Path:
    """Write ``plan.json`` (config, checkpoints, commit, runs); an existing one must plan the same runs
    with the same checkpoints (resume), else ConfigError."""
    from fly_g1_study.protocol import checkpoint_identity

    document = {
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "commit": git_commit(),
        "config": to_dict(cfg),
        "checkpoints": {c: checkpoint_identity(c, p) for c, p in cfg.controllers.items()},
        "runs": [{**asdict(r), "perturbation": r.perturbation.describe()} for r in runs],
    }
    path = out / "plan.json"
    if path.exists():
        old = json.loads(path.read_text())
        if old.get("runs") != document["runs"] or old.get("checkpoints") != document["checkpoints"]:
            raise ConfigError(f"{path} plans other runs or checkpoints; use another --out or --fresh")
        return path
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n")
    return path


def pending(runs: list[SweepRun], out: Path) -> list[SweepRun]:
    """The runs without a row in ``results.jsonl`` (a torn last line set aside first)."""
    done = {r["run_id"] for r in resume_rows(out)}
    return [r for r in runs if r.run_id not in done]


def play_sweep_run(run: SweepRun, policy_calls: int | None) -> dict[str, Any]:
    """Play one run in this worker (set up by :func:`fly_g1_study.headless.ensure_worker`); its row."""
    from fly_g1_sim.robot import robot_params
    from fly_g1_sim.runner import ModelCache, Simulator, run_episode
    from fly_g1_sim.terrain import make_terrain
    from fly_g1_study.headless import _WORKER, worker_controller

    if "sweep_sim" not in _WORKER:  # compiled models bounded: a sweep may visit many random terrain seeds
        cache = ModelCache(robot_params(), max_models=MAX_MODELS)
        _WORKER["sweep_sim"] = Simulator(make_terrain("flat"), models=cache)
        _WORKER["sweep_terrains"] = {}
    terrains = _WORKER["sweep_terrains"]
    key = (run.terrain, run.terrain_seed)
    if key not in terrains:
        while len(terrains) >= MAX_MODELS:
            terrains.pop(next(iter(terrains)))
        terrains[key] = make_terrain(run.terrain, run.terrain_seed or None)
    protocol = _WORKER["protocol"]
    if policy_calls is not None:  # a shorter episode: success needs proportionally less progress
        duration = protocol.duration_s * int(policy_calls) / protocol.policy_calls
        protocol = dataclasses.replace(protocol, policy_calls=int(policy_calls), duration_s=duration)
    start = time.perf_counter()
    rec = run_episode(
        worker_controller(run.controller),
        terrains[key],
        run.speed,
        run.yaw_offset,
        simulator=_WORKER["sweep_sim"],
        protocol=protocol,
        perturbation=run.perturbation,
        seed=run.seed,
    )
    m = rec.metrics
    return {
        "run_id": run.run_id,
        "controller": run.controller,
        "terrain": run.terrain,
        "terrain_seed": run.terrain_seed,
        "speed": run.speed,
        "yaw_offset": run.yaw_offset,
        "kind": run.kind,
        "level": run.level,
        "push_direction": run.perturbation.push_direction if run.kind == "push_impulse" else None,
        "repeat": run.repeat,
        "seed": run.seed,
        "success": bool(m.success),
        "terminated": bool(m.terminated),
        "termination_type": m.termination_type or "",
        "termination_time": m.termination_time,
        "steps": int(m.steps),
        "policy_calls": int(protocol.policy_calls),
        "forward_displacement": m.forward_displacement,
        "required_displacement": m.required_displacement,
        "velocity_rmse": m.velocity_rmse if np.isfinite(m.velocity_rmse) else None,
        "wall_s": time.perf_counter() - start,
    }


def sweep_task(run: SweepRun, policy_calls: int | None, controllers: dict[str, str]) -> dict[str, Any]:
    """One run as a task of any executor: set this worker up for ``controllers`` once, then play it."""
    from fly_g1_study.headless import ensure_worker

    ensure_worker(controllers)
    return play_sweep_run(run, policy_calls)


def _local_task(args: tuple[SweepRun, int | None, dict[str, str]]) -> dict[str, Any]:
    return sweep_task(*args)


def run_sweep(
    cfg: SweepConfig,
    runs: list[SweepRun],
    out: Path,
    executor: str = "local",
    address: str = "",
    workers: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Play every run of ``runs`` without a row in ``out/results.jsonl`` on the ``executor`` ("local":
    a process pool of ``workers``, default ``cfg.workers``; "ray": tasks on the cluster at ``address`` or
    on a head started for the sweep) and append each row as it finishes; returns the new rows."""
    from fly_g1_study.headless import _init_worker, map_local, progress_bar
    from fly_g1_study.ray_executor import absolute_checkpoints

    todo = pending(runs, out)
    if not todo:
        return []
    n_workers = int(cfg.workers if workers is None else workers)
    controllers = absolute_checkpoints(dict(cfg.controllers))
    calls = [(r, cfg.policy_calls, controllers) for r in todo]
    rows: list[dict[str, Any]] = []
    bar = progress_bar(len(runs), len(todo), progress, desc="sweep")

    def done(row: dict[str, Any]) -> None:
        append_jsonl(out / "results.jsonl", row)
        rows.append(row)
        bar.update(1)

    try:
        if executor == "ray":
            from fly_g1_study.ray_executor import map_ray

            map_ray(
                sweep_task,
                calls,
                done,
                address=address,
                num_cpus=n_workers,
                object_store_mb=int(cfg.ray.object_store_mb),
                max_retries=int(cfg.ray.max_retries),
            )
        elif executor == "local":
            map_local(_local_task, calls, done, n_workers, _init_worker, (controllers,))
        else:
            raise ValueError(f"unknown executor '{executor}' (local | ray)")
    finally:
        bar.close()
    return rows
