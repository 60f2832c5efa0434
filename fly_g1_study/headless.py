"""The headless back end of the study: every planned run through :func:`fly_g1_sim.runner.run_episode`,
in worker processes, with the probes as counterfactual calls that leave the rollout unchanged.

A run writes ``episodes/<run_id>.npz`` first, then its probe lines, then its row in ``results.jsonl``; a
resumed study skips every run whose row exists (a run killed half-way is redone from the start).
:func:`play_planned` is the one implementation of an episode: the local process pool runs it and writes
the files in the worker (:func:`run_planned`); the Ray executor (:mod:`fly_g1_study.ray_executor`) runs it
in a Ray task and writes the same files in the driver (:func:`write_episode`).
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_sim.runner import ControllerOutput, Observation
from fly_g1_study.metrics import extra_measures
from fly_g1_study.protocol import PlannedRun
from fly_g1_study.records import append_jsonl, drop_partial_probes, resume_rows, save_episode

_WORKER: dict[str, Any] = {}


class StudyController:
    """Wraps a controller; for T_graph logs z, class and group means per call and probes every k-th call.

    The probe at call t uses the inputs of call t (p_t, zero depth, beta_(t-1), h_(t-1), i.e. the state the
    call saw) through :func:`fly_g1_policy.intervention_probe.probe`, which only makes counterfactual calls.
    """

    def __init__(self, inner: Any, probe_every: int, depth_value: float) -> None:
        self.inner = inner
        self.name = inner.name
        self.probe_every = int(probe_every)
        self.depth_value = float(depth_value)
        self.is_graph = hasattr(inner, "tgraph")
        self.reset()

    def reset(self) -> None:
        self.inner.reset()
        self.z: list[np.ndarray] = []
        self.class_means: list[np.ndarray] = []
        self.group_means: list[np.ndarray] = []
        self.probes: list[dict[str, Any]] = []
        self.policy_s = 0.0
        self.probe_s = 0.0

    def act(self, obs: Observation) -> ControllerOutput:
        t0 = time.perf_counter()
        out = self.inner.act(obs)
        t1 = time.perf_counter()
        self.policy_s += t1 - t0
        if self.is_graph:
            tg = self.inner.tgraph
            h = tg.h
            self.z.append(np.asarray(self.inner.last_z, np.float32).copy())
            self.class_means.append(self.inner.labels.class_means(h).astype(np.float32))
            self.group_means.append(self.inner.labels.group_means(h).astype(np.float32))
            if self.probe_every and obs.step % self.probe_every == 0:
                from fly_g1_policy.intervention_probe import ProbeInputs, probe

                deltas = probe(tg, ProbeInputs.last_call(tg), self.depth_value)
                self.probes.append(
                    {"step": int(obs.step), "kinds": list(deltas), "delta": list(deltas.values())}
                )
                self.probe_s += time.perf_counter() - t1  # includes the core-state logging of this call
        return out


def _init_worker(controllers: dict[str, str]) -> None:
    """Build this process's simulator, protocol and controller cache for ``controllers`` (kind -> file)."""
    from fly_g1_sim.episode import load_protocol
    from fly_g1_sim.robot import subtree_mass
    from fly_g1_sim.runner import Simulator
    from fly_g1_sim.terrain import make_terrain

    _WORKER.clear()  # controllers cached for other checkpoints must not serve these
    _WORKER["checkpoints"] = dict(controllers)
    _WORKER["sim"] = Simulator(make_terrain("flat"))
    _WORKER["mass"] = subtree_mass(_WORKER["sim"].model)
    _WORKER["protocol"] = load_protocol()
    _WORKER["terrains"] = {}


def _controller(kind: str, reset: bool) -> Any:
    from fly_g1_policy.controllers import make_controller

    key = ("controller", kind, reset)
    if key not in _WORKER:
        _WORKER[key] = make_controller(
            kind, _WORKER["checkpoints"].get(kind, ""), reset_state_every_call=reset
        )
    return _WORKER[key]


def worker_controller(kind: str) -> Any:
    """This worker's intact controller ``kind`` (built once per process)."""
    return _controller(kind, False)


def ensure_worker(controllers: dict[str, str]) -> None:
    """:func:`_init_worker` unless this process is already set up for the same ``controllers``."""
    if _WORKER.get("checkpoints") != dict(controllers):
        _WORKER.clear()
        _init_worker(controllers)


@dataclass(frozen=True)
class PlayedEpisode:
    """One played planned run, not yet written: its row (``io_s`` still 0), arrays and probe lines."""

    row: dict[str, Any]
    arrays: dict[str, np.ndarray]
    probes: list[dict[str, Any]]  # probe lines of probes.jsonl, run_id first


def play_planned(run: PlannedRun, depth_value: float) -> PlayedEpisode:
    """Run one planned episode in this process (set up by :func:`ensure_worker`); writes nothing."""
    from fly_g1_sim.runner import run_episode
    from fly_g1_sim.terrain import make_terrain

    sim = _WORKER["sim"]
    terrains = _WORKER["terrains"]
    if run.terrain not in terrains:
        terrains[run.terrain] = make_terrain(run.terrain)
    if run.intervention not in ("intact", "reset"):
        raise ValueError(f"run {run.run_id}: unknown intervention '{run.intervention}'")
    inner = _controller(run.controller, run.intervention == "reset")
    ctl = StudyController(inner, run.probe_every, depth_value)
    start = time.perf_counter()
    rec = run_episode(ctl, terrains[run.terrain], run.speed, run.yaw_offset, simulator=sim)
    wall = time.perf_counter() - start
    arrays = {
        "time": rec.time,
        "base_pos": rec.base_pos,
        "base_quat": rec.base_quat,
        "base_lin_vel": rec.base_lin_vel,
        "base_ang_vel": rec.base_ang_vel,
        "q": rec.q,
        "qd": rec.qd,
        "height_above_ground": rec.height_above_ground,
        "observation": rec.observation,
        "raw_action": rec.raw_action,
        "targets": rec.targets,
        "actuator_force": rec.actuator_force,
    }
    if ctl.is_graph:
        arrays.update(
            z=np.asarray(ctl.z),
            class_means=np.asarray(ctl.class_means),
            group_means=np.asarray(ctl.group_means),
        )
    m = rec.metrics
    row = {
        "run_id": run.run_id,
        "controller": run.controller,
        "intervention": run.intervention,
        "terrain": run.terrain,
        "terrain_seed": rec.terrain_seed,
        "speed": run.speed,
        "yaw_offset": run.yaw_offset,
        "success": bool(m.success),
        "terminated": bool(m.terminated),
        "termination_type": m.termination_type or "",
        "termination_time": m.termination_time,
        "steps": int(m.steps),
        "forward_displacement": m.forward_displacement,
        "lateral_displacement": m.lateral_displacement,
        "velocity_rmse": m.velocity_rmse if np.isfinite(m.velocity_rmse) else None,
        "required_displacement": m.required_displacement,
        **extra_measures(arrays, m.forward_displacement, _WORKER["mass"], sim.params.policy_hz),
        "backend": "headless",
        "wall_s": wall,
        "policy_s": ctl.policy_s,  # inside run_episode: the controller calls only (no logging, no probes)
        "probe_s": ctl.probe_s,
        "io_s": 0.0,  # episode file + probe lines, set by write_episode (the row line: by the caller)
        "probes": len(ctl.probes),
    }
    return PlayedEpisode(row, arrays, [{"run_id": run.run_id, **p} for p in ctl.probes])


def write_episode(out: Path, played: PlayedEpisode) -> dict[str, Any]:
    """Write the episode file and the probe lines of ``played`` (in that order); returns its row with
    ``io_s`` (s) set. The caller appends the row to ``results.jsonl`` last."""
    t_io = time.perf_counter()
    save_episode(out / "episodes" / f"{played.row['run_id']}.npz", played.arrays)
    for line in played.probes:
        append_jsonl(out / "probes.jsonl", line)
    return {**played.row, "io_s": time.perf_counter() - t_io}


def run_planned(run: PlannedRun, out: Path, depth_value: float) -> dict[str, Any]:
    """Run one planned episode in this process and write its files; returns its row."""
    return write_episode(out, play_planned(run, depth_value))


def pending_runs(runs: list[PlannedRun], out: Path) -> list[PlannedRun]:
    """The runs of ``runs`` without a row in ``results.jsonl`` (a torn last line set aside first:
    :func:`fly_g1_study.records.resume_rows`); drops their partial probe lines."""
    done = {r["run_id"] for r in resume_rows(out)}
    todo = [r for r in runs if r.run_id not in done]
    if todo:
        drop_partial_probes(out, {r.run_id for r in todo})
    return todo


def progress_bar(total: int, todo: int, progress: bool, desc: str = "study") -> Any:
    """The study's tqdm bar (runs done of ``total``, rate and ETA); silent unless ``progress``."""
    from tqdm import tqdm

    return tqdm(total=total, initial=total - todo, desc=desc, unit="run", disable=not progress)


def map_local(
    task: Callable[[Any], Any],
    items: Iterable[Any],
    on_result: Callable[[Any], None],
    workers: int,
    initializer: Callable[..., None],
    initargs: tuple[Any, ...],
) -> None:
    """Run ``task`` on every item in a spawned process pool of ``workers`` set up by ``initializer``
    (0: in this process, after ``initializer``), calling ``on_result`` here as each finishes (any order)."""
    if workers > 0:
        ctx = mp.get_context("spawn")
        with ctx.Pool(workers, initializer=initializer, initargs=initargs) as pool:
            for result in pool.imap_unordered(task, list(items)):
                on_result(result)
    else:
        initializer(*initargs)
        for item in items:
            on_result(task(item))


def _task(args: tuple[PlannedRun, str, float]) -> dict[str, Any]:
    run, out, depth_value = args
    return run_planned(run, Path(out), depth_value)


def run_headless(
    runs: list[PlannedRun],
    out: Path,
    controllers: dict[str, str],
    depth_value: float,
    workers: int,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every planned run without a row in ``results.jsonl`` in a local process pool of ``workers``
    (0: in this process) and append the rows as they finish."""
    todo = pending_runs(runs, out)
    if not todo:
        return []
    bar = progress_bar(len(runs), len(todo), progress)
    rows: list[dict[str, Any]] = []

    def done(row: dict[str, Any]) -> None:
        append_jsonl(out / "results.jsonl", row)
        rows.append(row)
        bar.update(1)

    tasks = [(r, str(out), depth_value) for r in todo]
    try:
        map_local(_task, tasks, done, workers, _init_worker, (controllers,))
    finally:
        bar.close()
    return rows
