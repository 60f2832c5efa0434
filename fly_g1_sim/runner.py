"""Headless in-process episode runner and the simulator it drives.

One policy call (eq. 4 of the study)::

    sensors(x_t) -> O -> p_t -> controller.act -> q*_t (29, SDK) -> 20 x Phi_0.001 -> x_{t+1}

:class:`Simulator` owns ``(model, data)`` for one terrain and is what the ROS ``sim_node`` wraps;
:func:`run_episode` runs one protocol condition and returns an :class:`EpisodeRecord` with every step.
Termination and metrics follow :mod:`fly_g1_sim.episode` and are evaluated on post-step states. An
episode may be perturbed (:mod:`fly_g1_sim.perturbation`): the simulator applies the perturbation given
to :meth:`Simulator.reset`, so every caller (runner, study and sweep workers, sim_node) shares one
implementation.

Record layout: *state* arrays have ``steps + 1`` rows (row 0 is the spawn state, row t+1 the state after
call t); *call* arrays have ``steps`` rows (the observation, action and targets of call t, and the actuator
forces of the last physics substep of call t).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol as TypingProtocol

import mujoco
import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.episode import (
    EpisodeMetrics,
    Protocol,
    check_termination,
    episode_metrics,
    heading_frame_velocity,
    load_protocol,
    roll_pitch_yaw,
)
from fly_g1_sim.events import EpisodeEvent
from fly_g1_sim.interface import SensorReader, SensorReading, build_observation
from fly_g1_sim.perturbation import (
    ModelNominal,
    ObservationChannel,
    Perturbation,
    Sensed,
    apply_to_model,
    push_force,
)
from fly_g1_sim.robot import ModelIndex, RobotParams, build_model, robot_params, spawn
from fly_g1_sim.terrain import TerrainInstance, make_terrain

STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
"""MuJoCo state components saved/restored: the full integration state incl. the solver warm start."""


@dataclass(frozen=True)
class Observation:
    """What a controller receives at one policy call (pre-step state)."""

    step: int
    """Policy call index t (0-based)."""
    time: float
    """Simulation time (s)."""
    quat_wxyz: np.ndarray
    """(4,) base orientation, body -> world (IMU)."""
    gyro_body: np.ndarray
    """(3,) body-frame angular velocity, rad/s (IMU)."""
    q_sdk: np.ndarray
    """(29,) joint positions, rad, SDK order."""
    qd_sdk: np.ndarray
    """(29,) joint velocities, rad/s, SDK order."""
    command: np.ndarray
    """(3,) command (vx m/s, vy m/s, yaw rate rad/s)."""
    prev_raw_action: np.ndarray
    """The controller's previous raw action (zeros(15) at t = 0)."""
    p: np.ndarray
    """(82,) study observation (eqs. S-obs-raw/S-obs-scale)."""
    base_pos: np.ndarray
    """(3,) privileged: world pelvis position (m)."""
    base_quat: np.ndarray
    """(4,) privileged: world pelvis orientation (w, x, y, z)."""
    ground_height: Callable[[np.ndarray, np.ndarray], np.ndarray] = field(repr=False)
    """Privileged: the terrain's ground-height query (NaN outside its domain)."""


@dataclass(frozen=True)
class ControllerOutput:
    """A controller's answer: its raw action (15 or 29) and the joint targets (29, rad, SDK order) it
    obtained through :mod:`fly_g1_sim.interface`."""

    raw_action: np.ndarray
    targets: np.ndarray


class Controller(TypingProtocol):
    """Anything the runner (and the ROS policy node) can drive."""

    name: str

    def reset(self) -> None:
        """Clear internal state (recurrent states, previous action, clocks) for a new episode."""
        ...

    def act(self, obs: Observation) -> ControllerOutput:
        """Return the action and joint targets for one policy call."""
        ...


class ModelCache:
    """Compiled models keyed by (terrain name, seed), shared by the simulators of one process (RL workers
    run many on the same terrains); ``max_models`` > 0 drops the oldest beyond that many.

    The models are compiled with ``params``, but simulators whose params differ only in the timestep may
    share them: :meth:`Simulator.step` sets its own timestep on the shared model before stepping, so R1's
    mixed-physics workers keep one cache, not two."""

    def __init__(self, params: RobotParams, max_models: int = 0, per_simulator: int = 3) -> None:
        self.params = params
        self.max_models = int(max_models)
        self.per_simulator = int(per_simulator)
        """How many (model, data) pairs each simulator using this cache keeps."""
        self._models: dict[tuple[str, int | None], tuple[mujoco.MjModel, ModelNominal]] = {}

    def model(self, terrain: TerrainInstance) -> mujoco.MjModel:
        return self.entry(terrain)[0]

    def entry(self, terrain: TerrainInstance) -> tuple[mujoco.MjModel, ModelNominal]:
        """The compiled model of ``terrain`` and its unperturbed values."""
        key = (terrain.name, terrain.seed)
        if key not in self._models:
            while self.max_models and len(self._models) >= self.max_models:
                self._models.pop(next(iter(self._models)))
            model = build_model(terrain, self.params)[0]
            self._models[key] = (model, ModelNominal.of(model))
        return self._models[key]


class Simulator:
    """MuJoCo model + data of the contract robot on one terrain.

    ``step(targets)`` holds the 29 targets for ``substeps`` physics steps in one ``mj_step`` call.
    Compiled models are cached per (terrain name, seed), so ``reset`` on a known terrain is cheap.
    ``reset(..., perturbation=...)`` sets the episode's perturbation (:mod:`fly_g1_sim.perturbation`);
    :meth:`sensed` is what the controller's input of the current call is built from.
    """

    def __init__(
        self, terrain: TerrainInstance, params: RobotParams | None = None, models: ModelCache | None = None
    ) -> None:
        """``models``: compiled models shared with other simulators of the same ``params`` (each keeps its
        own MjData); it also bounds how many terrains this simulator keeps."""
        self.params = params or robot_params()
        self._shared = models
        self._max_models = models.per_simulator if models is not None else 0
        self._models: dict[tuple[str, int | None], tuple[mujoco.MjModel, mujoco.MjData, ModelNominal]] = {}
        self.command = np.zeros(3)
        self.seed: int | None = None
        self.perturbation = Perturbation()
        self.calls = 0
        """Policy calls stepped since the last reset."""
        self._load(terrain)
        self._begin_episode()

    def _load(self, terrain: TerrainInstance) -> None:
        key = (terrain.name, terrain.seed)
        if key not in self._models:
            while self._max_models and len(self._models) >= self._max_models:
                self._models.pop(next(iter(self._models)))
            if self._shared is None:
                model, data = build_model(terrain, self.params)
                self._models[key] = (model, data, ModelNominal.of(model))
            else:
                model, nominal = self._shared.entry(terrain)
                self._models[key] = (model, mujoco.MjData(model), nominal)
        self.terrain = terrain
        self.model, self.data, self._nominal = self._models[key]
        self.index = ModelIndex.from_model(self.model, self.params)
        self._reader = SensorReader(self.model, self.params)
        self._state_size = mujoco.mj_stateSize(self.model, STATE_SPEC)
        b = self.index.base_qpos
        self._pos = slice(b, b + 3)
        self._quat = slice(b + 3, b + 7)
        v = self.index.base_qvel
        self._linvel = slice(v, v + 3)
        self._angvel = slice(v + 3, v + 6)

    def reset(
        self,
        terrain: TerrainInstance | None = None,
        speed: float = 0.0,
        yaw: float = 0.0,
        seed: int | None = None,
        perturbation: Perturbation | None = None,
    ) -> None:
        """Spawn on ``terrain`` (default: the current one) with command (speed, 0, 0) and base yaw ``yaw``,
        perturbed by ``perturbation`` (None: none) for this episode.

        ``seed`` seeds the episode's observation noise; the spawn itself is deterministic. A model shared
        through a :class:`ModelCache` carries the perturbation of the latest reset of any simulator using it.
        """
        if terrain is not None and (terrain.name, terrain.seed) != (self.terrain.name, self.terrain.seed):
            self._load(terrain)
        self.command = np.array([float(speed), 0.0, 0.0])
        self.seed = seed
        self.perturbation = perturbation or Perturbation()
        apply_to_model(self.model, self.data, self._nominal, self.perturbation)
        if self.perturbation.motor_strength != 1.0:
            self.set_gains()
        spawn(self.model, self.data, self.terrain, yaw=yaw, params=self.params, index=self.index)
        self._begin_episode()

    def _begin_episode(self) -> None:
        """Per-episode state of the perturbation: call count, push window, observation channel."""
        p, prm = self.perturbation, self.params
        self.calls = 0
        self._push_start, self._push_calls = p.push_calls(prm.policy_hz)
        self._push = p.push_impulse > 0.0
        self._push_world: np.ndarray | None = None
        self._channel = ObservationChannel(p, self.seed, prm.ang_vel_scale, prm.joint_vel_scale)
        self._sensed: tuple[int, Sensed] | None = None

    def step(self, targets29: np.ndarray) -> None:
        """Hold joint targets (29,) rad, SDK order, for ``substeps`` physics steps (with the push's force
        while it acts)."""
        self.data.ctrl[:] = targets29
        if self.model.opt.timestep != self.params.timestep:  # a model shared across timesteps (ModelCache)
            self.model.opt.timestep = self.params.timestep
        if self._push:
            self._set_push_force()
        mujoco.mj_step(self.model, self.data, nstep=self.params.substeps)
        self.calls += 1

    def _set_push_force(self) -> None:
        """The pelvis's applied force for call ``calls``: the push inside its window, else zero."""
        k = self.calls - self._push_start
        body = self.index.pelvis_body
        if 0 <= k < self._push_calls:
            if self._push_world is None:  # direction: the heading at the push's first call
                period = self.params.substeps * self.params.timestep
                self._push_world = push_force(self.perturbation, self.base_quat(), self._push_calls, period)
            self.data.xfrc_applied[body, :3] = self._push_world
        else:
            self.data.xfrc_applied[body, :] = 0.0

    def sensed(self) -> Sensed:
        """What the controller's input of the current call is built from: the sensor reading and the
        privileged base pose, through the episode's noise and latency. Without either it reads the current
        state; with them the channel advances once per call (repeated reads at one call give the same
        object; :meth:`restore_state` does not rewind it)."""
        if self._channel.passthrough:
            return Sensed(self.sensors(), self.base_pos(), self.base_quat())
        if self._sensed is None or self._sensed[0] != self.calls:
            true = Sensed(self.sensors(), self.base_pos(), self.base_quat())
            self._sensed = (self.calls, self._channel(true))
        return self._sensed[1]

    def sensors(self) -> SensorReading:
        """IMU and joint-state quantities of the current state."""
        return self._reader.read(self.data)

    def sensors_of(self, qpos: np.ndarray, qvel: np.ndarray) -> SensorReading:
        """:meth:`sensors` of states (N, nq) / (N, nv) laid out as this simulator's (those of simulators of
        the same robot, stacked): each field (N, k)."""
        return self._reader.read_state(qpos, qvel)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def base_pos(self) -> np.ndarray:
        """(3,) world pelvis position (m)."""
        return self.data.qpos[self._pos].copy()

    def base_quat(self) -> np.ndarray:
        """(4,) world pelvis orientation (w, x, y, z)."""
        return self.data.qpos[self._quat].copy()

    def base_lin_vel(self) -> np.ndarray:
        """(3,) world-frame pelvis linear velocity (m/s)."""
        return self.data.qvel[self._linvel].copy()

    def base_ang_vel(self) -> np.ndarray:
        """(3,) body-frame pelvis angular velocity (rad/s)."""
        return self.data.qvel[self._angvel].copy()

    def height_above_ground(self) -> float:
        """Pelvis height above the ground under it (m); NaN outside the terrain's height-query domain."""
        x, y, z = self.data.qpos[self._pos]
        return z - self.terrain.ground_height(x, y)

    def termination(self, protocol: Protocol) -> str | None:
        """The study's termination rule on the current (post-step) state: "domain" | "height" |
        "orientation" | None. The one check shared by the headless runner and sim_node."""
        roll, pitch, _ = roll_pitch_yaw(self.data.qpos[self._quat])
        return check_termination(self.height_above_ground(), roll, pitch, protocol)

    def set_gains(self, kp: np.ndarray | None = None, kd: np.ndarray | None = None) -> None:
        """Servo gains (29,) SDK order for the following steps, times the episode's motor strength; None
        restores the configured gains."""
        kp = self.params.kp if kp is None else np.asarray(kp, dtype=np.float64)
        kd = self.params.kd if kd is None else np.asarray(kd, dtype=np.float64)
        s = self.perturbation.motor_strength
        if s != 1.0:
            kp, kd = kp * s, kd * s
        m = self.model
        m.actuator_gainprm[:, 0] = kp  # actuators are in SDK order (ctrl = q*)
        m.actuator_biasprm[:, 1] = -kp
        m.actuator_biasprm[:, 2] = -kd

    def save_state(self) -> np.ndarray:
        """Exact simulator state (mjSTATE_INTEGRATION: time, qpos, qvel, act, warm start, ctrl, ...)."""
        state = np.empty(self._state_size)
        mujoco.mj_getState(self.model, self.data, state, STATE_SPEC)
        return state

    def restore_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`save_state` and recompute derived quantities (sensors)."""
        mujoco.mj_setState(self.model, self.data, state, STATE_SPEC)
        mujoco.mj_forward(self.model, self.data)


@dataclass(frozen=True)
class Event:
    """An episode event: ``kind`` is RESET, TERMINATION (``detail`` = the type), SUCCESS or
    INSUFFICIENT_PROGRESS, at policy call ``step`` and sim time ``time`` [s]."""

    kind: EpisodeEvent
    step: int
    time: float
    detail: str = ""


@dataclass(frozen=True)
class EpisodeRecord:
    """Full record of one episode (see module docstring for the row layout)."""

    controller: str
    terrain: str
    terrain_seed: int | None
    speed: float
    yaw_offset: float
    # state arrays, steps + 1 rows
    time: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_lin_vel: np.ndarray
    """World frame (m/s)."""
    base_ang_vel: np.ndarray
    """Body frame (rad/s)."""
    q: np.ndarray
    qd: np.ndarray
    height_above_ground: np.ndarray
    # call arrays, steps rows
    observation: np.ndarray
    raw_action: np.ndarray
    targets: np.ndarray
    actuator_force: np.ndarray
    events: tuple[Event, ...]
    metrics: EpisodeMetrics

    @property
    def steps(self) -> int:
        return self.metrics.steps


def study_prev_action(prev_raw: np.ndarray) -> np.ndarray:
    """The 15 previous-action entries of ``p``: the raw action itself for 15-output controllers, the
    policy-joint entries (SDK -> policy order) for 29-output controllers."""
    return prev_raw if prev_raw.shape[0] == joints.NUM_POLICY_JOINTS else prev_raw[joints.POLICY_SDK_INDEX]


def _no_ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.full(np.shape(x), np.nan)


def make_observation(
    step: int,
    time: float,
    reading: SensorReading,
    command: np.ndarray,
    prev_raw_action: np.ndarray,
    base_pos: np.ndarray | None = None,
    base_quat: np.ndarray | None = None,
    ground_height: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> Observation:
    """The controller input of one call, with ``p`` from the shared observation builder (O).

    Used by the headless runner and by policy_node (which has no privileged base pose or terrain: NaN).
    """
    p = build_observation(
        reading.quat_wxyz,
        reading.gyro_body,
        command,
        reading.q_sdk,
        reading.qd_sdk,
        study_prev_action(prev_raw_action),
    )
    return Observation(
        step=step,
        time=time,
        quat_wxyz=reading.quat_wxyz,
        gyro_body=reading.gyro_body,
        q_sdk=reading.q_sdk,
        qd_sdk=reading.qd_sdk,
        command=command,
        prev_raw_action=prev_raw_action,
        p=p,
        base_pos=np.full(3, np.nan) if base_pos is None else base_pos,
        base_quat=np.full(4, np.nan) if base_quat is None else base_quat,
        ground_height=_no_ground if ground_height is None else ground_height,
    )


def observe(sim: Simulator, step: int, prev_raw_action: np.ndarray) -> Observation:
    """The controller input of call ``step`` from ``sim``'s current state, privileged fields included
    (base pose, ground query; through the episode's noise and latency, :meth:`Simulator.sensed`): for
    training loops that drive a :class:`Simulator` directly."""
    seen = sim.sensed()
    return make_observation(
        step, sim.time, seen.reading, sim.command.copy(), prev_raw_action, seen.base_pos, seen.base_quat,
        sim.terrain.ground_height,
    )  # fmt: skip


def run_episode(
    controller: Controller,
    terrain: TerrainInstance | str,
    speed: float,
    yaw_offset: float = 0.0,
    *,
    simulator: Simulator | None = None,
    protocol: Protocol | None = None,
    max_calls: int | None = None,
    perturbation: Perturbation | None = None,
    seed: int | None = None,
) -> EpisodeRecord:
    """Run one condition: spawn, reset the controller, call it up to ``protocol.policy_calls`` times.

    Args:
        controller: any :class:`Controller`.
        terrain: an instance or a configured name (evaluation seed).
        speed: forward command v (m/s).
        yaw_offset: initial base yaw (rad).
        simulator: reused (and reset) if given, else created.
        max_calls: the number of calls to make instead of ``protocol.policy_calls``: fewer (smoke
            tests) or more (the replay of a recorded episode longer than the protocol); success needs
            ``protocol.policy_calls`` calls either way.
        perturbation: what the episode is perturbed by (None: nothing; :mod:`fly_g1_sim.perturbation`).
            The record's ``observation`` rows are the controller's (perturbed) input.
        seed: the episode seed (observation noise).
    """
    if isinstance(terrain, str):
        terrain = make_terrain(terrain)
    protocol = protocol or load_protocol()
    sim = simulator or Simulator(terrain)
    sim.reset(terrain, speed=speed, yaw=yaw_offset, seed=seed, perturbation=perturbation)
    controller.reset()
    n = protocol.policy_calls if max_calls is None else int(max_calls)
    nj = joints.NUM_JOINTS

    time = np.empty(n + 1)
    base_pos = np.empty((n + 1, 3))
    base_quat = np.empty((n + 1, 4))
    lin_vel = np.empty((n + 1, 3))
    ang_vel = np.empty((n + 1, 3))
    q = np.empty((n + 1, nj))
    qd = np.empty((n + 1, nj))
    hrel = np.empty(n + 1)
    obs_p = np.empty((n, 82))
    targets = np.empty((n, nj))
    force = np.empty((n, nj))
    raw: list[np.ndarray] = []

    d, ix = sim.data, sim.index
    pos_s, quat_s, lin_s, ang_s = sim._pos, sim._quat, sim._linvel, sim._angvel
    ground = sim.terrain.ground_height
    command = sim.command.copy()
    command.setflags(write=False)

    def record_state(k: int) -> None:
        time[k] = d.time
        base_pos[k] = d.qpos[pos_s]
        base_quat[k] = d.qpos[quat_s]
        lin_vel[k] = d.qvel[lin_s]
        ang_vel[k] = d.qvel[ang_s]
        q[k] = d.qpos[ix.joint_qpos]
        qd[k] = d.qvel[ix.joint_qvel]
        hrel[k] = base_pos[k, 2] - ground(base_pos[k, 0], base_pos[k, 1])

    record_state(0)
    condition = f"terrain={terrain.name} speed={speed} yaw={yaw_offset}"
    if not sim.perturbation.is_none:
        condition += f" perturbation: {sim.perturbation.describe()}"
    events = [Event(EpisodeEvent.RESET, 0, float(d.time), condition)]
    prev_raw = np.zeros(joints.NUM_POLICY_JOINTS)
    term_type: str | None = None
    term_time: float | None = None
    steps = 0
    for t in range(n):
        seen = sim.sensed()
        obs = make_observation(
            t, float(d.time), seen.reading, command, prev_raw, seen.base_pos, seen.base_quat, ground
        )
        out = controller.act(obs)
        sim.step(out.targets)
        obs_p[t] = obs.p
        targets[t] = out.targets
        force[t] = d.actuator_force
        prev_raw = np.array(out.raw_action, dtype=np.float64)
        raw.append(prev_raw)
        record_state(t + 1)
        steps = t + 1
        term_type = sim.termination(protocol)
        if term_type is not None:
            term_time = float(time[t + 1])
            events.append(Event(EpisodeEvent.TERMINATION, steps, term_time, term_type))
            break

    sl = slice(0, steps + 1)
    yaw = np.array([roll_pitch_yaw(qq)[2] for qq in base_quat[1 : steps + 1]])
    planar = heading_frame_velocity(lin_vel[1 : steps + 1], yaw)
    metrics = episode_metrics(base_pos[sl], planar, term_type, term_time, steps, speed, protocol)
    if term_type is None:
        events.append(Event(EpisodeEvent.completion(metrics.success), steps, float(time[steps])))
    return EpisodeRecord(
        controller=controller.name,
        terrain=terrain.name,
        terrain_seed=terrain.seed,
        speed=float(speed),
        yaw_offset=float(yaw_offset),
        time=time[sl],
        base_pos=base_pos[sl],
        base_quat=base_quat[sl],
        base_lin_vel=lin_vel[sl],
        base_ang_vel=ang_vel[sl],
        q=q[sl],
        qd=qd[sl],
        height_above_ground=hrel[sl],
        observation=obs_p[:steps],
        raw_action=np.asarray(raw).reshape(steps, -1),
        targets=targets[:steps],
        actuator_force=force[:steps],
        events=tuple(events),
        metrics=metrics,
    )
