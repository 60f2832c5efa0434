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
from fly_g1_policy.r1 import r1_inputs
from fly_g1_policy.reference import WalkerObservation
from fly_g1_policy.rl.feet import Feet
from fly_g1_policy.rl.rewards import Reward, StepQuantities
from fly_g1_sim import joints
from fly_g1_sim.episode import load_protocol, roll_pitch_yaw, wrap_angle
from fly_g1_sim.interface import projected_gravity, targets_from_action29
from fly_g1_sim.robot import robot_params
from fly_g1_sim.runner import ModelCache, Simulator, observe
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


def training_params(cfg: dict[str, Any]):
    """The robot contract with the training timestep (``physics.timestep`` x ``physics.substeps``)."""
    ph = cfg["physics"]
    base = robot_params()
    dt, n = float(ph["timestep"]), int(ph["substeps"])
    if abs(dt * n * base.policy_hz - 1.0) > 1e-9:
        raise ValueError(f"rl.yaml physics: {n} x {dt} s is not one {base.policy_hz} Hz call")
    return dataclasses.replace(base, timestep=dt, substeps=n)


def env_physics(cfg: dict[str, Any]) -> tuple[list[Any], ModelCache]:
    """(RobotParams of each of a worker's ``envs_per_worker`` envs, the worker's compiled-model cache).

    The first ``physics.contract_envs`` (default 0) envs roll out at the robot contract's timestep (what
    evaluation uses), the rest at the training timestep. All share one cache: the physics differ only in
    the timestep, which each simulator sets before it steps (see :class:`fly_g1_sim.runner.ModelCache`)."""
    n = int(cfg["envs_per_worker"])
    k = int(cfg["physics"].get("contract_envs", 0))
    if not 0 <= k <= n:
        raise ValueError(f"rl.yaml physics.contract_envs: {k} is not in [0, envs_per_worker = {n}]")
    train, contract = training_params(cfg), robot_params()
    cache = ModelCache(train, int(cfg["physics"]["max_cached_models"]))
    return [contract if i < k else train for i in range(n)], cache


def _physics(params: Any) -> tuple[float, int]:
    return float(params.timestep), int(params.substeps)


def terrain_physics(cfg: dict[str, Any]) -> dict[str, Any]:
    """RobotParams per terrain type of ``physics.per_terrain`` ({type: {timestep, substeps}}): the physics
    envs outside ``contract_envs`` roll those types out at (e.g. 2.5 ms x 8, where MuJoCo keeps the
    contract's 5 ms contact time constant, which it raises to 2 x timestep at 5 ms)."""
    base = robot_params()
    out = {}
    for name, ph in (cfg["physics"].get("per_terrain") or {}).items():
        if set(ph) != {"timestep", "substeps"}:
            raise ValueError(f"rl.yaml physics.per_terrain.{name} needs exactly timestep and substeps")
        dt, n = float(ph["timestep"]), int(ph["substeps"])
        if abs(dt * n * base.policy_hz - 1.0) > 1e-9:
            raise ValueError(f"rl.yaml physics.per_terrain.{name}: {n} x {dt} s is not one call")
        out[str(name)] = dataclasses.replace(base, timestep=dt, substeps=n)
    return out


class TerrainEnv:
    """Reset on a sampled (terrain, level, seed, speed, yaw); step with a 29-entry raw action."""

    def __init__(
        self,
        cfg: dict[str, Any],
        rng: np.random.Generator,
        models: ModelCache | None = None,
        params: Any = None,
    ) -> None:
        """``models``: the worker's shared compiled-model cache (one is made if None); ``params``: the
        RobotParams to roll out with (default: :func:`training_params` of ``cfg``)."""
        self.cfg = cfg
        self.rng = rng
        self.protocol = load_protocol()
        self.calls = round(float(cfg["episode"]["duration_s"]) * robot_params().policy_hz)
        self.walker = WalkerObservation()
        self.scan = HeightScan()
        self.reward = Reward(cfg["rewards"])
        self.feet_cfg = {k: float(v) for k, v in cfg.get("feet", {}).items()}
        need = {"lookahead", "max_normal_z", "rise_min", "margin"}
        if self.reward.needs_feet and not need <= set(self.feet_cfg):
            raise ValueError(f"rl.yaml: the foot reward terms need feet: {sorted(need)}")
        self._feet: Feet | None = None
        self.sigma = float(cfg["tracking_sigma"])
        if self.reward.weights.get("heading", 0.0) != 0.0 and "heading_sigma" not in cfg:
            raise ValueError("rl.yaml: the heading reward term needs heading_sigma (rad)")
        self.heading_sigma = float(cfg.get("heading_sigma", 1.0))  # read only if the term is weighted
        lo, hi = cfg["episode"]["terrain_seeds"]
        self.seed_pool = [
            int(s) for s in rng.integers(lo, hi + 1, size=int(cfg["episode"]["seeds_per_terrain"]))
        ]
        self._terrains: dict[tuple[str, int, int | None], Any] = {}
        self.sim: Simulator | None = None
        self.params = params if params is not None else training_params(cfg)
        self.env_params = self.params
        """The env's own physics; an episode on a ``per_terrain`` type uses that type's instead, unless
        the env rolls out at the contract's physics."""
        self.per_terrain = terrain_physics(cfg)
        self.contract_physics = _physics(self.params) == _physics(robot_params())
        self.models = models or ModelCache(self.params, int(cfg["physics"]["max_cached_models"]))
        self.swing_offset = float(self.feet_cfg.get("swing_phase_offset", 0.0))
        self.swing_target = float(self.feet_cfg.get("swing_target", 0.05))
        if self.reward.weights.get("swing_clearance", 0.0) != 0.0:
            need_swing = {"swing_phase_offset", "swing_target"}
            if not need_swing <= set(self.feet_cfg):
                raise ValueError(f"rl.yaml: swing_clearance needs feet: {sorted(need_swing)}")

    def _terrain(self, name: str, level: int, difficulty: float) -> Any:
        kind_random = make_terrain(name).kind in RANDOM_KINDS
        seed = int(self.rng.choice(self.seed_pool)) if kind_random else None
        key = (name, level, seed)
        if key not in self._terrains:
            t = make_terrain(name, seed=seed, difficulty=difficulty)
            self._terrains[key] = dataclasses.replace(t, name=f"{name}@{level}")
            if len(self._terrains) > 4 * int(self.cfg["physics"]["max_cached_models"]):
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
        ep = self.cfg["episode"]
        self.speed = float(self.rng.uniform(*ep["speed"]))
        yaw = float(self.rng.uniform(*ep["yaw_offset"]))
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
        self.yaw0 = self._yaw()
        self.walker.reset()
        self.prev_raw = np.zeros(joints.NUM_JOINTS)

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """(actor inputs (287,), critic inputs (287 + len(CRITIC_EXTRAS),)) of the current (pre-call)
        state."""
        sim = self.sim
        obs = observe(sim, self.t, self.prev_raw)
        x = r1_inputs(self.walker, self.scan, obs)
        h = sim.height_above_ground()
        yaw = self._yaw()
        extras = np.array(
            [*self._v_heading(yaw), h if np.isfinite(h) else 0.0, self._yaw_drift(yaw)], dtype=np.float32
        )
        return x, np.concatenate([x, extras])

    def _yaw(self) -> float:
        """The current base yaw (rad)."""
        return float(roll_pitch_yaw(self.sim.base_quat())[2])

    def _yaw_drift(self, yaw: float) -> float:
        """rad in [-pi, pi): base yaw ``yaw`` minus the episode's start yaw."""
        return float(wrap_angle(yaw - self.yaw0))

    def _v_heading(self, yaw: float) -> np.ndarray:
        """(3,) base linear velocity (m/s) in the frame of base yaw ``yaw`` (rad)."""
        v = self.sim.base_lin_vel()
        c, s = np.cos(yaw), np.sin(yaw)
        return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]])

    def _foot_quantities(self, yaw: float) -> dict[str, Any]:
        """StepQuantities foot fields of the post-step state at base yaw ``yaw`` (rad; empty when no foot
        term is weighted)."""
        if not self.reward.needs_feet:
            return {}
        sim, f = self.sim, self.feet_cfg
        feet = self._feet
        if feet is None or feet.model is not sim.model:
            # one reader, for the current model only: a cache of readers would keep every model the
            # ModelCache evicts alive (session 5's first try 7 grew each worker to 12 GB that way)
            feet = self._feet = Feet(sim.model, sim.index)
        fs = feet.read(sim.data, sim.terrain, yaw, f["lookahead"], f["max_normal_z"])
        return {"foot_contact": fs.contact, "foot_stumble": fs.stumble, "foot_clearance": fs.clearance,
                "foot_rise": fs.rise, "rise_min": f["rise_min"], "clearance_margin": f["margin"]}  # fmt: skip

    def step(self, raw29: np.ndarray) -> tuple[float, bool, bool, EpisodeOutcome | None]:
        """Apply one call; (reward, terminated, truncated, outcome if the episode ended)."""
        sim = self.sim
        swing = np.maximum(0.0, np.sin(self.walker.phase + self.swing_offset))  # the phase this call acts in
        sim.step(targets_from_action29(raw29, self.walker.action_scale))
        self.walker.advance(raw29)
        idx = joints.POLICY_SDK_INDEX
        term = sim.termination(self.protocol)
        yaw = self._yaw()
        drift = self._yaw_drift(yaw)
        q = StepQuantities(
            v_heading=self._v_heading(yaw), w_body=sim.base_ang_vel(),
            gravity_body=projected_gravity(sim.base_quat()),
            command=sim.command, torques=sim.data.actuator_force, action15=raw29[idx],
            prev_action15=self.prev_raw[idx], terminated=term is not None, sigma=self.sigma,
            v_start=self._v_heading(self.yaw0), yaw_drift=drift, heading_sigma=self.heading_sigma,
            swing_weight=swing, swing_target=self.swing_target, **self._foot_quantities(yaw),
        )  # fmt: skip
        r, _ = self.reward(q)
        self.prev_raw = np.asarray(raw29, dtype=np.float64)
        self.t += 1
        self.ret += r
        terminated = term is not None
        truncated = not terminated and self.t >= self.limit
        outcome = None
        if terminated or truncated:
            progress = float(sim.base_pos()[0]) - self.x0
            need = self.protocol.success_factor * self.speed * self.calls / robot_params().policy_hz
            outcome = EpisodeOutcome(
                self.terrain_name, self.level, self.speed, self.t, progress, terminated,
                truncated and progress >= need, self.ret, self.limit < self.calls,
                self.contract_physics, drift,
            )  # fmt: skip
        return r, terminated, truncated, outcome
