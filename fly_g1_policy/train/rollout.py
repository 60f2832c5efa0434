"""Rollout workers: student-driven episodes labelled by the teacher, and student-only evaluation.

Everything goes through the shared body side: :class:`fly_g1_sim.runner.Simulator` (physics contract,
termination rule), :func:`fly_g1_sim.runner.observe` (the shared 82-dim observation builder) and
:func:`fly_g1_sim.interface.targets_from_action15` (the action map). Worker processes are started with
``spawn`` and never import torch.

Per call t of a collected episode:
    p_t   = O(state_t, command, a_exec_{t-1})                      (the student's observation, 82)
    y_t   = teacher's raw action at state_t, policy joints (15)   (label; teacher prev action = a_exec)
    a_S   = student(p_t; carried beta, h)                          (NumPy float64 core)
    a_exec = beta y_t + (1 - beta) a_S + noise                     (executed, clipped by the action map)
Teacher takeover (HG-DAgger-like; ``takeover_threshold`` > 0): when ||a_S - y_t||_inf exceeds the threshold,
the teacher's action alone is executed for ``takeover_calls`` calls, then control returns to the mix. The
student thus drives its own state distribution most of the time, and the states where it went wrong are
labelled together with the teacher's recovery, instead of ending the episode in a fall after ~1-2 s.
"""

from __future__ import annotations

import multiprocessing as mp
from dataclasses import dataclass
from typing import Any

import numpy as np

from fly_g1_policy.core import Params
from fly_g1_policy.train.student import CoreController
from fly_g1_sim import joints

_WORKER: dict[str, Any] = {}


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to collect: condition, teacher share, noise and its seed."""

    terrain: str
    terrain_seed: int | None
    speed: float
    yaw: float
    beta: float
    noise_std: float
    noise_seed: int
    max_calls: int
    takeover_threshold: float = 0.0
    """Raw-action inf-norm deviation that hands control to the teacher (0 = never)."""
    takeover_calls: int = 0
    phase_sync: bool = False
    """Re-set the teacher's gait clock at every foot touchdown (:mod:`fly_g1_policy.train.phase`)."""


@dataclass
class Episode:
    """Collected data: p (T, 82) float32, labels (T, 15) float32, and the outcome."""

    p: np.ndarray
    labels: np.ndarray
    steps: int
    terminated: bool
    forward_displacement: float
    student_share: float
    """Share of the executed action that came from the student, averaged over the calls."""


def _init_worker(teacher_kind: str, teacher_checkpoint: str = "") -> None:
    from fly_g1_policy.controllers import make_controller
    from fly_g1_sim.episode import load_protocol
    from fly_g1_sim.runner import Simulator
    from fly_g1_sim.terrain import make_terrain

    _WORKER["teacher"] = make_controller(teacher_kind, teacher_checkpoint)
    _WORKER["teacher_id"] = (teacher_kind, teacher_checkpoint)
    _WORKER["protocol"] = load_protocol()
    _WORKER["sim"] = Simulator(make_terrain("flat"))
    _WORKER["touchdown_phase"] = None


def ensure_worker(teacher_kind: str, teacher_checkpoint: str = "") -> None:
    """Set this process up as a rollout worker of this teacher unless it already is one (a Ray worker
    process runs many tasks: it builds the teacher, protocol and simulator once, as a pool worker does)."""
    if _WORKER.get("teacher_id") != (teacher_kind, teacher_checkpoint):
        _init_worker(teacher_kind, teacher_checkpoint)


def _touchdown_phase() -> np.ndarray:
    """The teacher's touchdown phases, measured once per worker (3 short flat episodes)."""
    from fly_g1_policy.train.phase import measure_touchdown_phase

    if _WORKER["touchdown_phase"] is None:
        _WORKER["touchdown_phase"] = measure_touchdown_phase(
            _WORKER["sim"], _WORKER["teacher"], _terrain("flat", None), (0.3, 0.5, 0.8), 250
        )
    return _WORKER["touchdown_phase"]


def _terrain(name: str, seed: int | None):
    from fly_g1_sim.terrain import make_terrain

    key = ("terrain", name, seed)
    if key not in _WORKER:
        _WORKER[key] = make_terrain(name, seed)
    return _WORKER[key]


def teacher_label(raw: np.ndarray, clip: float) -> np.ndarray:
    """The teacher's 29 (SDK order) or 15 (policy order) raw action as a 15-entry policy-order label."""
    raw = np.asarray(raw, dtype=np.float64)
    a15 = raw[joints.POLICY_SDK_INDEX] if raw.shape[0] == joints.NUM_JOINTS else raw
    return np.clip(a15, -clip, clip)


def collect_episode(params: Params, spec: EpisodeSpec) -> Episode:
    """Run one mixed-control episode in this worker and return its labelled observations."""
    from fly_g1_policy.train.phase import FootContacts, resync
    from fly_g1_sim.interface import targets_from_action15
    from fly_g1_sim.runner import observe

    sim, teacher, protocol = _WORKER["sim"], _WORKER["teacher"], _WORKER["protocol"]
    clip = sim.params.action_clip
    td_phase = _touchdown_phase() if spec.phase_sync else None
    contacts = FootContacts()
    sim.reset(_terrain(spec.terrain, spec.terrain_seed), speed=spec.speed, yaw=spec.yaw)
    teacher.reset()
    student = CoreController(params)
    rng = np.random.default_rng(spec.noise_seed)
    n = spec.max_calls
    ps = np.zeros((n, 82), np.float32)
    ys = np.zeros((n, 15), np.float32)
    prev = np.zeros(joints.NUM_POLICY_JOINTS)
    x0 = float(sim.base_pos()[0])
    steps, terminated = 0, False
    takeover, student_calls = 0, 0
    for t in range(n):
        obs = observe(sim, t, prev)  # privileged pose and ground for a privileged teacher (R1); p is blind
        y = teacher_label(teacher.act(obs).raw_action, clip)
        a_s = student.raw_action(obs.p)
        if takeover == 0 and spec.takeover_threshold > 0 and np.abs(a_s - y).max() > spec.takeover_threshold:
            takeover = spec.takeover_calls
        if takeover > 0:
            a = y.copy()
            takeover -= 1
        else:
            a = spec.beta * y + (1.0 - spec.beta) * a_s
            student_calls += 1
        if spec.noise_std > 0:
            a = a + rng.normal(0.0, spec.noise_std, a.shape)
        a = np.clip(a, -clip, clip)
        sim.step(targets_from_action15(a))
        _sync_teacher_previous_action(teacher, a)
        if td_phase is not None:
            resync(teacher, td_phase, contacts.touchdowns(sim))
        ps[t], ys[t] = obs.p, y
        prev = a
        steps = t + 1
        if sim.termination(protocol) is not None:
            terminated = True
            break
    return Episode(
        p=ps[:steps],
        labels=ys[:steps],
        steps=steps,
        terminated=terminated,
        forward_displacement=float(sim.base_pos()[0]) - x0,
        student_share=(1.0 - spec.beta) * student_calls / max(steps, 1),
    )


def _sync_teacher_previous_action(teacher: Any, executed15: np.ndarray) -> None:
    """The teacher's previous-action input becomes what was executed on the policy joints (its arm entries
    keep its own outputs: arms are held either way)."""
    prev = getattr(teacher, "prev_action", None)
    if prev is None:
        return
    if prev.shape[0] == joints.NUM_JOINTS:
        prev[joints.POLICY_SDK_INDEX] = executed15
    else:
        prev[:] = executed15


def evaluate_condition(params: Params, condition: tuple[Any, ...]) -> dict[str, Any]:
    """Student alone on ``(terrain, speed m/s, yaw rad[, seed])`` (study protocol, headless runner): the
    terrain's evaluation instance, or its instance of ``seed`` for a random terrain; metrics as a dict."""
    from fly_g1_sim.runner import run_episode

    terrain, speed, yaw = condition[:3]
    inst = _terrain(terrain, int(condition[3]) if len(condition) > 3 else None)
    rec = run_episode(CoreController(params), inst, float(speed), float(yaw), simulator=_WORKER["sim"])
    m = rec.metrics
    return {
        "terrain": terrain,
        "seed": inst.seed,
        "speed": float(speed),
        "yaw": float(yaw),
        "success": bool(m.success),
        "steps": int(m.steps),
        "forward_displacement": float(m.forward_displacement),
        "velocity_rmse": float(m.velocity_rmse),
        "termination_type": m.termination_type or "",
    }


def _collect_task(args: tuple[Params, EpisodeSpec]) -> Episode:
    return collect_episode(*args)


def _eval_task(args: tuple[Params, tuple[Any, ...]]) -> dict[str, Any]:
    return evaluate_condition(*args)


class RolloutPool:
    """``workers`` spawned processes (or in-process when workers == 0) for collection and evaluation.

    Results come back in task order, so a run does not depend on scheduling. The same tasks run as Ray
    tasks in :class:`fly_g1_policy.train.ray_rollout.RayRolloutPool` (same interface).
    """

    def __init__(self, workers: int, teacher_kind: str, teacher_checkpoint: str = "") -> None:
        self.workers = int(workers)
        if self.workers > 0:
            ctx = mp.get_context("spawn")
            self._pool = ctx.Pool(
                self.workers, initializer=_init_worker, initargs=(teacher_kind, teacher_checkpoint)
            )
        else:
            self._pool = None
            _init_worker(teacher_kind, teacher_checkpoint)

    def collect(self, params: Params, specs: list[EpisodeSpec]) -> list[Episode]:
        tasks = [(params, s) for s in specs]
        if self._pool is None:
            return [_collect_task(t) for t in tasks]
        return self._pool.map(_collect_task, tasks, chunksize=1)

    def evaluate(self, params: Params, conditions: list[tuple[Any, ...]]) -> list[dict[str, Any]]:
        tasks = [(params, tuple(c)) for c in conditions]
        if self._pool is None:
            return [_eval_task(t) for t in tasks]
        return self._pool.map(_eval_task, tasks, chunksize=1)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def __enter__(self) -> RolloutPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
