"""One R1 training environment: the shared :class:`fly_g1_sim.runner.Simulator` on curriculum terrains.

Same robot contract, terrain generation, spawn, observation builders, action map and termination rule as
evaluation; only the physics timestep may be coarser (``rl.yaml`` physics: 5 ms x 4 per 50 Hz call, except
the first ``contract_envs`` envs of each worker, which keep the contract's 1 ms x 20, and the terrain types
of ``per_terrain``, which the other envs roll out at their own timestep) and random terrain instances use
training seeds. Episodes end on the study's termination rule or at the time limit
(``truncated``: the learner bootstraps the value there).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from fly_g1_policy.height_scan import HeightScan
from fly_g1_policy.reference import WalkerObservation
from fly_g1_policy.rl.feet import Feet, clearance_and_rise, contacts_and_ends, shin_contacts, side_forces
from fly_g1_policy.rl.rewards import SWING_TERMS, Reward, StepQuantities, reward_terms
from fly_g1_policy.schemas import RLConfig
from fly_g1_sim import joints
from fly_g1_sim.episode import (
    check_termination,
    heading_frame_velocity,
    is_success,
    load_protocol,
    roll_pitch_yaw,
    wrap_angle,
)
from fly_g1_sim.interface import projected_gravity, targets_from_action29
from fly_g1_sim.robot import robot_params
from fly_g1_sim.runner import ModelCache, Simulator
from fly_g1_sim.terrain import make_terrain

RANDOM_KINDS = ("blocks", "heightfield")

CRITIC_EXTRAS = ("v_heading_x", "v_heading_y", "v_heading_z", "pelvis_height", "yaw_drift")
"""The critic's privileged inputs after the actor's, in order (m/s, m/s, m/s, m, rad)."""


@dataclass
class EpisodeOutcome:
    """A finished episode, for the curriculum and the log."""

    terrain: str
    level: int
    speed: float
    steps: int
    progress_m: float
    terminated: bool
    success: bool
    ret: float
    partial: bool = False
    """A shortened first episode (spreads the resets of an env batch); not a curriculum outcome."""
    contract_physics: bool = False
    """Rolled out at the robot contract's timestep (evaluation's), not the training one."""
    yaw_drift: float = 0.0
    """rad: base yaw at the end minus at the start (wrapped to [-pi, pi))."""


def training_params(cfg: RLConfig):
    """The robot contract with the training timestep (``physics.timestep`` x ``physics.substeps``)."""
    ph = cfg.physics
    base = robot_params()
    dt, n = float(ph.timestep), int(ph.substeps)
    if abs(dt * n * base.policy_hz - 1.0) > 1e-9:
        raise ValueError(f"rl.yaml physics: {n} x {dt} s is not one {base.policy_hz} Hz call")
    return dataclasses.replace(base, timestep=dt, substeps=n)


def env_physics(cfg: RLConfig) -> tuple[list[Any], ModelCache]:
    """(RobotParams of each of a worker's ``envs_per_worker`` envs, the worker's compiled-model cache).

    The first ``physics.contract_envs`` (default 0) envs roll out at the robot contract's timestep (what
    evaluation uses), the rest at the training timestep. All share one cache: the physics differ only in
    the timestep, which each simulator sets before it steps (see :class:`fly_g1_sim.runner.ModelCache`)."""
    n = int(cfg.envs_per_worker)
    k = int(cfg.physics.contract_envs)
    if not 0 <= k <= n:
        raise ValueError(f"rl.yaml physics.contract_envs: {k} is not in [0, envs_per_worker = {n}]")
    train, contract = training_params(cfg), robot_params()
    cache = ModelCache(train, int(cfg.physics.max_cached_models))
    return [contract if i < k else train for i in range(n)], cache


def _physics(params: Any) -> tuple[float, int]:
    return float(params.timestep), int(params.substeps)


def terrain_physics(cfg: RLConfig) -> dict[str, Any]:
    """RobotParams per terrain type of ``physics.per_terrain`` ({type: {timestep, substeps}}): the physics
    envs outside ``contract_envs`` roll those types out at (e.g. 2.5 ms x 8, where MuJoCo keeps the
    contract's 5 ms contact time constant, which it raises to 2 x timestep at 5 ms)."""
    base = robot_params()
    out = {}
    for name, ph in (cfg.physics.per_terrain or {}).items():
        dt, n = float(ph.timestep), int(ph.substeps)
        if abs(dt * n * base.policy_hz - 1.0) > 1e-9:
            raise ValueError(f"rl.yaml physics.per_terrain.{name}: {n} x {dt} s is not one call")
        out[str(name)] = dataclasses.replace(base, timestep=dt, substeps=n)
    return out


class TerrainEnv:
    """Reset on a sampled (terrain, level, seed, speed, yaw); step with a 29-entry raw action."""

    def __init__(
        self,
        cfg: RLConfig,
        rng: np.random.Generator,
        models: ModelCache | None = None,
        params: Any = None,
    ) -> None:
        """``models``: the worker's shared compiled-model cache (one is made if None); ``params``: the
        RobotParams to roll out with (default: :func:`training_params` of ``cfg``)."""
        self.cfg = cfg
        self.rng = rng
        self.protocol = load_protocol()
        self.calls = round(float(cfg.episode.duration_s) * robot_params().policy_hz)
        self.walker = WalkerObservation(gait_period_s=cfg.gait_period_s)
        self.scan = HeightScan()
        self.reward = Reward(reward_terms(cfg.rewards))
        self.feet_cfg = cfg.feet
        if self.reward.needs_feet and self.feet_cfg is None:
            raise ValueError("rl.yaml: the foot reward terms need the feet section")
        self._feet: Feet | None = None
        lo, hi = cfg.episode.terrain_seeds
        self.seed_pool = [int(s) for s in rng.integers(lo, hi + 1, size=int(cfg.episode.seeds_per_terrain))]
        self._terrains: dict[tuple[str, int, int | None], Any] = {}
        self._kinds: dict[str, str] = {}
        self._batch: TerrainEnvs | None = None
        self.sim: Simulator | None = None
        self.params = params if params is not None else training_params(cfg)
        self.env_params = self.params
        """The env's own physics; an episode on a ``per_terrain`` type uses that type's instead, unless
        the env rolls out at the contract's physics."""
        self.per_terrain = terrain_physics(cfg)
        self.contract_physics = _physics(self.params) == _physics(robot_params())
        self.models = models or ModelCache(self.params, int(cfg.physics.max_cached_models))
        offset = None if self.feet_cfg is None else self.feet_cfg.swing_phase_offset
        self.swing_offset = float(offset if offset is not None else 0.0)
        swing = [k for k in SWING_TERMS if self.reward.weights.get(k, 0.0) != 0.0]
        if swing and offset is None:
            raise ValueError(f"rl.yaml: {swing[0]} needs feet.swing_phase_offset (rad)")
        shins = None if self.feet_cfg is None else self.feet_cfg.shin_geoms
        self.shin_geoms = tuple(shins or ())
        if self.reward.weights.get("shin_contact", 0.0) != 0.0 and not self.shin_geoms:
            raise ValueError("rl.yaml: shin_contact needs feet.shin_geoms (collision geom names)")

    def _terrain(self, name: str, level: int, difficulty: float) -> Any:
        if name not in self._kinds:
            self._kinds[name] = make_terrain(name).kind
        seed = int(self.rng.choice(self.seed_pool)) if self._kinds[name] in RANDOM_KINDS else None
        key = (name, level, seed)
        if key not in self._terrains:
            t = make_terrain(name, seed=seed, difficulty=difficulty)
            self._terrains[key] = dataclasses.replace(t, name=f"{name}@{level}")
            if len(self._terrains) > 4 * int(self.cfg.physics.max_cached_models):
                self._terrains.pop(next(iter(self._terrains)))
        return self._terrains[key]

    def reset(
        self,
        terrains: list[str],
        weights: np.ndarray,
        levels: dict[str, int],
        difficulty: list[float],
        max_calls: int | None = None,
    ) -> None:
        """Start an episode on a terrain drawn with ``weights`` at its curriculum level; ``max_calls``
        shortens it (the first episode of each env, so that an env batch does not reset in step)."""
        self.limit = self.calls if max_calls is None else max(1, min(int(max_calls), self.calls))
        name = str(self.rng.choice(terrains, p=weights))
        self.level = int(levels[name])
        terrain = self._terrain(name, self.level, difficulty[self.level])
        ep = self.cfg.episode
        self.speed = float(self.rng.uniform(*ep.speed))
        yaw = float(self.rng.uniform(*ep.yaw_offset))
        env_contract = _physics(self.env_params) == _physics(robot_params())
        self.params = self.env_params if env_contract else self.per_terrain.get(name, self.env_params)
        self.contract_physics = _physics(self.params) == _physics(robot_params())
        if self.sim is None:
            self.sim = Simulator(terrain, self.params, self.models)
        self.sim.params = self.params
        self.sim.reset(terrain, speed=self.speed, yaw=yaw)
        self.terrain_name = name
        self.t = 0
        self.ret = 0.0
        self.x0 = float(self.sim.base_pos()[0])
        self.yaw0 = float(roll_pitch_yaw(self.sim.base_quat())[2])
        self.walker.reset()
        self.prev_raw = np.zeros(joints.NUM_JOINTS)

    def feet(self) -> Feet:
        """The foot reader of the current model (one, for the current model only: a cache of readers would
        keep every model the ModelCache evicts alive)."""
        if self._feet is None or self._feet.model is not self.sim.model:
            self._feet = Feet(self.sim.model, self.sim.index, self.shin_geoms)
        return self._feet

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """(actor inputs (287,), critic inputs (287 + len(CRITIC_EXTRAS),)) of the current (pre-call)
        state: :meth:`TerrainEnvs.observe` of this env alone."""
        x, c = self._alone().observe()
        return x[0], c[0]

    def step(self, raw29: np.ndarray) -> tuple[float, bool, bool, EpisodeOutcome | None]:
        """Apply one call; (reward, terminated, truncated, outcome if the episode ended):
        :meth:`TerrainEnvs.step` of this env alone."""
        r, te, tr, outs, _ = self._alone().step(np.asarray(raw29, dtype=np.float64)[None])
        return float(r[0]), bool(te[0]), bool(tr[0]), outs[0]

    def _alone(self) -> TerrainEnvs:
        if self._batch is None:
            self._batch = TerrainEnvs([self])
        return self._batch


@dataclass
class _State:
    """Per env of a batch, the quantities of the current state (N envs)."""

    pos: np.ndarray
    """(N, 3) world pelvis position (m)."""
    quat: np.ndarray
    """(N, 4) pelvis orientation, body -> world (w, x, y, z)."""
    lin_vel: np.ndarray
    """(N, 3) world-frame pelvis velocity (m/s)."""
    gyro: np.ndarray
    """(N, 3) body-frame angular velocity (rad/s)."""
    q: np.ndarray
    """(N, 29) joint positions (rad), SDK order."""
    qd: np.ndarray
    """(N, 29) joint velocities (rad/s)."""
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    """(N,) rad each."""
    phase: np.ndarray
    """(N, 2) the walkers' gait clocks (rad)."""
    prev_action: np.ndarray
    """(N, 29) the walkers' previous raw actions."""
    command: np.ndarray
    """(N, 3) velocity commands (speed m/s, 0, 0)."""
    yaw0: np.ndarray
    """(N,) base yaw at the episode start (rad)."""


class TerrainEnvs:
    """Envs stepped together (a worker's): physics and ground queries per env, then the observations,
    rewards, terminations and outcomes of all envs at once (one array operation for every env, where the
    per-env work is a few MuJoCo reads and one ground query per call). The envs' models share one robot's
    qpos / qvel layout (terrains add no joints)."""

    def __init__(self, envs: list[TerrainEnv]) -> None:
        self.envs = envs
        e = envs[0]
        self.cfg, self.protocol, self.reward, self.scan = e.cfg, e.protocol, e.reward, e.scan
        self.walker = e.walker  # the observation layout (each env keeps its own clock)
        self.feet_cfg = e.feet_cfg
        self.idx = joints.POLICY_SDK_INDEX
        self.swing_offset = np.array([env.swing_offset for env in envs])
        """(N,) rad: each env's swing phase offset."""

    def _state(
        self, envs: list[TerrainEnv], phase: np.ndarray | None = None, prev_action: np.ndarray | None = None
    ) -> _State:
        """The state of ``envs``; ``phase`` (N, 2) rad / ``prev_action`` (N, 29): their walkers' clocks and
        previous raw actions where the caller has them (else read from the walkers)."""
        n, sim = len(envs), envs[0].sim
        qpos, qvel = np.empty((n, sim.model.nq)), np.empty((n, sim.model.nv))
        for i, e in enumerate(envs):
            qpos[i], qvel[i] = e.sim.data.qpos, e.sim.data.qvel
        reading = sim.sensors_of(qpos, qvel)
        quat = qpos[:, sim._quat]
        rpy = np.array([roll_pitch_yaw(w) for w in quat.tolist()]).reshape(-1, 3)
        episode = np.array([(e.speed, e.yaw0) for e in envs]).reshape(-1, 2)
        command = np.zeros((n, 3))
        command[:, 0] = episode[:, 0]
        if phase is None or prev_action is None:
            phase = np.stack([e.walker.phase for e in envs])
            prev_action = np.stack([e.walker.prev_action for e in envs])
        return _State(
            pos=qpos[:, sim._pos], quat=quat, lin_vel=qvel[:, sim._linvel], gyro=reading.gyro_body,
            q=reading.q_sdk, qd=reading.qd_sdk, roll=rpy[:, 0], pitch=rpy[:, 1], yaw=rpy[:, 2],
            phase=phase, prev_action=prev_action, command=command, yaw0=episode[:, 1],
        )  # fmt: skip

    def _ground(self, envs: list[TerrainEnv], st: _State, extra: np.ndarray | None = None) -> np.ndarray:
        """(N, k) ground heights (m), one query per env: under the scan grid, the pelvis point, then
        ``extra`` (N, k_extra, 2) points."""
        pts = [self.scan.world_points_many(st.pos, st.yaw.tolist()), st.pos[:, None, :2]]
        if extra is not None:
            pts.append(extra)
        allp = np.concatenate(pts, axis=1)
        out = np.empty(allp.shape[:2])
        for i, (e, p) in enumerate(zip(envs, allp, strict=True)):
            out[i] = e.sim.terrain.ground_height(p[:, 0], p[:, 1])
        return out

    def _inputs(
        self, envs: list[TerrainEnv], st: _State, ground: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(actor (N, 287), critic (N, 292)) float32 from the state and the ground under the scan grid and
        the pelvis (N, 188)."""
        walker = self.walker.vectors(st.phase, st.prev_action, st.gyro, st.command, st.q, st.qd, st.quat)
        n_scan = self.scan.size
        scan = self.scan.scaled(st.pos[:, 2:3], ground[:, :n_scan])
        x = np.concatenate([walker, scan], axis=1)
        h = st.pos[:, 2] - ground[:, n_scan]
        drift = wrap_angle(st.yaw - st.yaw0)
        extras = np.concatenate(
            [_heading_frame(st.lin_vel, st.yaw), np.where(np.isfinite(h), h, 0.0)[:, None], drift[:, None]],
            axis=1,
        ).astype(np.float32)
        return x, np.concatenate([x, extras], axis=1)

    def observe(self, which: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(actor inputs (N, 287), critic inputs (N, 287 + len(CRITIC_EXTRAS))) float32 of the current
        (pre-call) states of the envs ``which`` (default: all)."""
        envs = self.envs if which is None else [self.envs[i] for i in which]
        st = self._state(envs)
        return self._inputs(envs, st, self._ground(envs, st))

    def step(
        self, raw: np.ndarray
    ) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, list[EpisodeOutcome | None], tuple[np.ndarray, np.ndarray]
    ]:
        """Apply one call to every env: raw (N, 29). Returns rewards (N,), terminated (N,), truncated (N,),
        each env's outcome if its episode ended, and the inputs of the post-step states (the next call's,
        before any reset), as :meth:`observe` gives them."""
        envs, f = self.envs, self.feet_cfg
        phase = np.stack([e.walker.phase for e in envs])
        swing = np.maximum(0.0, np.sin(phase + self.swing_offset[:, None]))
        for e, target in zip(envs, targets_from_action29(raw, self.walker.action_scale), strict=True):
            e.sim.step(target)
        raw64 = np.array(raw, dtype=np.float64)  # this call's actions, kept by the walkers and the envs
        st = self._state(envs, self.walker.advance_many([e.walker for e in envs], raw64, phase), raw64)
        feet: dict[str, Any] = {}
        extra = None
        if self.reward.needs_feet:
            readers = [e.feet() for e in envs]
            contact, stumble, ends = contacts_and_ends(
                readers, [e.sim.data for e in envs], float(f.max_normal_z)
            )
            low, extra = readers[0].points(ends, st.yaw, float(f.lookahead))
            datas = [e.sim.data for e in envs]
            weights = self.reward.weights
            if weights.get("feet_stumble_force", 0.0) != 0.0:
                feet["foot_force"] = side_forces(readers, datas)
            if weights.get("shin_contact", 0.0) != 0.0:
                feet["shin_contacts"] = shin_contacts(readers, datas)
        ground = self._ground(envs, st, extra)
        n_scan = self.scan.size
        if extra is not None:
            clearance, rise = clearance_and_rise(low, ground[:, n_scan + 1 :])
            feet.update(foot_contact=contact, foot_stumble=stumble, foot_clearance=clearance, foot_rise=rise)
        h = st.pos[:, 2] - ground[:, n_scan]
        term = [
            check_termination(hi, r, p, self.protocol)
            for hi, r, p in zip(h.tolist(), st.roll.tolist(), st.pitch.tolist(), strict=True)
        ]
        terminated = np.array([t is not None for t in term])
        drift = wrap_angle(st.yaw - st.yaw0)
        prev = np.stack([e.prev_raw for e in envs])
        q = StepQuantities(
            v_heading=_heading_frame(st.lin_vel, st.yaw), w_body=st.gyro,
            gravity_body=projected_gravity(st.quat), command=st.command,
            torques=np.stack([e.sim.data.actuator_force for e in envs]), action15=raw[:, self.idx],
            prev_action15=prev[:, self.idx], terminated=terminated,
            v_start=_heading_frame(st.lin_vel, st.yaw0), yaw_drift=drift, swing_weight=swing, **feet,
        )  # fmt: skip
        rewards, _ = self.reward(q)
        truncated, outcomes = self._count_call(envs, raw64, rewards, terminated, st, drift)
        return rewards, terminated, truncated, outcomes, self._inputs(envs, st, ground[:, : n_scan + 1])

    def _count_call(
        self,
        envs: list[TerrainEnv],
        raw: np.ndarray,
        rewards: np.ndarray,
        terminated: np.ndarray,
        st: _State,
        drift: np.ndarray,
    ) -> tuple[np.ndarray, list[EpisodeOutcome | None]]:
        """Count the call in each env's episode (raw actions (N, 29) float64, kept as the envs' previous
        ones; rewards (N,), terminated (N,), yaw drifts (N,) rad): truncated (N,) and each env's outcome if
        its episode ended."""
        truncated = np.zeros(len(envs), dtype=bool)
        outcomes: list[EpisodeOutcome | None] = []
        hz = robot_params().policy_hz
        for i, (e, r, te) in enumerate(zip(envs, rewards.tolist(), terminated.tolist(), strict=True)):
            e.prev_raw = raw[i]
            e.t += 1
            e.ret += r
            truncated[i] = not te and e.t >= e.limit
            out = None
            if te or truncated[i]:
                progress = float(st.pos[i, 0]) - e.x0
                need = self.protocol.success_factor * e.speed * e.calls / hz
                success = is_success(te, e.t, e.limit, progress, need)
                out = EpisodeOutcome(
                    e.terrain_name, e.level, e.speed, e.t, progress, te, success, e.ret,
                    e.limit < e.calls, e.contract_physics, float(drift[i]),
                )  # fmt: skip
            outcomes.append(out)
        return truncated, outcomes


def _heading_frame(v: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 3) world velocities (N, 3) in the frames of yaws (N,) rad (the vertical component unchanged)."""
    return np.concatenate([heading_frame_velocity(v, yaw), v[:, 2:3]], axis=1)
