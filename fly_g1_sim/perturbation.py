"""Perturbations of an episode: part of the simulator's episode definition (:class:`Perturbation`).

One :class:`Perturbation` is given to :meth:`fly_g1_sim.runner.Simulator.reset` (the headless runner's
:func:`~fly_g1_sim.runner.run_episode`, the study and sweep workers, and ``sim_node`` through
:class:`~fly_g1_sim.lockstep.LockstepCore` all reach the simulator that way); the simulator applies it with
the helpers of this module. The default perturbation changes nothing: the episode is bit-identical to one
without it.

Kinds and units:

* push: an impulse ``push_impulse`` [N s] on the pelvis body (at its centre of mass), applied as a constant
  world-frame force ``push_impulse / duration`` through ``xfrc_applied`` over ``push_calls`` whole policy
  calls from call ``push_call`` (``push_time`` [s] and ``push_duration`` [s] rounded to the 20 ms call grid,
  at least one call), in the horizontal direction ``push_direction`` [rad] of the heading frame at the
  push's first call (0 = forward, +pi/2 = left). The whole robot's linear momentum changes by the impulse
  (plus what gravity and contacts add meanwhile).
* payload: ``payload_mass`` [kg] added to the torso body's mass (a point mass at its centre of mass: the
  inertia tensor and the centre of mass are unchanged); the model's derived constants are recomputed.
* ground friction: every terrain geom's friction (sliding, torsional, rolling) times ``friction_scale``;
  terrain geoms have the higher contact priority, so this scales the friction of every contact.
* motor strength: every servo's ``kp``, ``kd`` and torque limit (actuator force range and joint actuator
  force range) times ``motor_strength``, i.e. every servo torque of eq. S-servo times that factor.
* observation noise: Gaussian noise of standard deviation ``obs_noise_std`` in the units of the study
  observation ``p`` on each sensed entry (IMU and joint state; not the command nor the previous action):
  joint positions std ``sigma`` rad, joint velocities ``sigma / joint_vel_scale`` rad/s, angular velocity
  ``sigma / ang_vel_scale`` rad/s, orientation a body-frame rotation of std ``sigma`` rad per axis (the
  projected gravity then moves by about ``sigma``). Drawn from the episode seed, so a run is reproducible.
* observation latency: with ``obs_latency`` = 1 the controller's input at call t holds the (noised)
  sensor reading and the privileged base pose of call t-1 (call 0 sees its own); the command and the
  controller's own previous action are current.

Pure numpy and MuJoCo; the ROS node validates its parameters with :func:`perturbation_from_mapping`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from fly_g1_sim.interface import SensorReading

PAYLOAD_BODY = "torso_link"
"""Body that carries the payload mass."""
PUSH_BODY = "pelvis"
"""Body the push force acts on."""
NOISE_SEED_TAG = 0x0B5E
"""Second entry of the noise generator's seed sequence (the first is the episode seed)."""


@dataclass(frozen=True)
class Perturbation:
    """What an episode is perturbed by (module docstring); the default changes nothing.

    Raises ValueError naming the field, the value and the accepted range on a bad value."""

    push_impulse: float = 0.0
    """N s: size of the push (0 = no push)."""
    push_direction: float = 0.0
    """rad: direction of the push in the heading frame (0 forward, pi/2 left, pi backward)."""
    push_time: float = 2.0
    """s after the episode's start: first policy call of the push (rounded to the call grid)."""
    push_duration: float = 0.1
    """s: how long the push force acts (rounded to whole policy calls, at least one)."""
    payload_mass: float = 0.0
    """kg added to the torso body."""
    friction_scale: float = 1.0
    """Factor on the terrain's friction (> 0)."""
    motor_strength: float = 1.0
    """Factor on every servo's kp, kd and torque limit (> 0)."""
    obs_noise_std: float = 0.0
    """Noise standard deviation in units of the observation p (>= 0)."""
    obs_latency: int = 0
    """Policy calls the controller's sensor input lags behind (0 or 1)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            kind = int if f.name == "obs_latency" else float
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"perturbation '{f.name}' must be a number, got {value!r}")
            if kind is int and value != int(value):
                raise ValueError(f"perturbation '{f.name}' must be an integer, got {value!r}")
            if not math.isfinite(float(value)):
                raise ValueError(f"perturbation '{f.name}' must be finite, got {value!r}")
            object.__setattr__(self, f.name, kind(value))
        for name, low, high, low_open in RANGES:
            value = getattr(self, name)
            if value < low or value > high or (low_open and value == low):
                bracket = "(" if low_open else "["
                raise ValueError(f"perturbation '{name}' must be in {bracket}{low}, {high}], got {value!r}")

    @property
    def is_none(self) -> bool:
        """Whether this changes nothing (the default, whatever the unused push timing)."""
        return (
            self.push_impulse == 0.0
            and self.payload_mass == 0.0
            and self.friction_scale == 1.0
            and self.motor_strength == 1.0
            and self.obs_noise_std == 0.0
            and self.obs_latency == 0
        )

    def push_calls(self, policy_hz: float) -> tuple[int, int]:
        """(first call, number of calls) of the push on the grid of ``policy_hz`` [Hz] calls."""
        return round(self.push_time * policy_hz), max(1, round(self.push_duration * policy_hz))

    def describe(self) -> str:
        """The fields that differ from the default, ``name=value`` joined by spaces ("none" if none)."""
        default = Perturbation()
        parts = [
            f"{f.name}={getattr(self, f.name)}"
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        ]
        return " ".join(parts) if parts else "none"


RANGES: tuple[tuple[str, float, float, bool], ...] = (
    ("push_impulse", 0.0, 1000.0, False),
    ("push_direction", -2 * math.pi, 2 * math.pi, False),
    ("push_time", 0.0, 3600.0, False),
    ("push_duration", 0.0, 10.0, True),
    ("payload_mass", 0.0, 100.0, False),
    ("friction_scale", 0.0, 10.0, True),
    ("motor_strength", 0.0, 10.0, True),
    ("obs_noise_std", 0.0, 10.0, False),
    ("obs_latency", 0, 1, False),
)
"""(field, low, high, low excluded): the accepted value of each field."""

FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Perturbation))
"""Field names, which are also sim_node's parameter names and the sweep's perturbation kinds' keys."""


def perturbation_from_mapping(values: dict[str, Any]) -> Perturbation:
    """The :class:`Perturbation` of the entries of ``values`` named like its fields (others ignored), e.g.
    sim_node's parameters; ValueError on a bad value."""
    return Perturbation(**{k: values[k] for k in FIELDS if k in values})


@dataclass(frozen=True)
class ModelNominal:
    """The unperturbed values of the model fields a perturbation changes, taken right after compiling."""

    payload_body: int
    body_mass: float
    """kg of the payload body."""
    ground_geoms: np.ndarray
    """Indices of the terrain geoms (those of the world body)."""
    ground_friction: np.ndarray
    """(n_ground, 3) their friction."""
    forcerange: np.ndarray
    """(nu, 2) actuator force ranges, N m."""
    jnt_actfrcrange: np.ndarray
    """(njnt, 2) joint actuator force ranges, N m."""
    gainprm: np.ndarray
    """(nu, 10) actuator gain parameters (``[:, 0]`` = kp)."""
    biasprm: np.ndarray
    """(nu, 10) actuator bias parameters (``[:, 1:3]`` = -kp, -kd)."""

    @classmethod
    def of(cls, model: mujoco.MjModel) -> ModelNominal:
        ground = np.flatnonzero(model.geom_bodyid == 0)
        body = model.body(PAYLOAD_BODY).id
        return cls(
            payload_body=body,
            body_mass=float(model.body_mass[body]),
            ground_geoms=ground,
            ground_friction=model.geom_friction[ground].copy(),
            forcerange=model.actuator_forcerange.copy(),
            jnt_actfrcrange=model.jnt_actfrcrange.copy(),
            gainprm=model.actuator_gainprm.copy(),
            biasprm=model.actuator_biasprm.copy(),
        )


def apply_to_model(
    model: mujoco.MjModel, data: mujoco.MjData, nominal: ModelNominal, perturbation: Perturbation
) -> None:
    """Set payload, friction and torque limits of ``perturbation`` on ``model`` from ``nominal`` (writes
    only what differs from the model's current values; recomputes derived constants when the mass
    changes, which uses ``data`` as scratch: spawn afterwards). Without a motor-strength change the
    compiled gains are restored; with one the simulator scales them
    (:meth:`fly_g1_sim.runner.Simulator.set_gains`)."""
    mass = nominal.body_mass + perturbation.payload_mass
    if model.body_mass[nominal.payload_body] != mass:
        model.body_mass[nominal.payload_body] = mass
        mujoco.mj_setConst(model, data)
    friction = nominal.ground_friction * perturbation.friction_scale
    if not np.array_equal(model.geom_friction[nominal.ground_geoms], friction):
        model.geom_friction[nominal.ground_geoms] = friction
    s = perturbation.motor_strength
    if not np.array_equal(model.actuator_forcerange, nominal.forcerange * s):
        model.actuator_forcerange[:] = nominal.forcerange * s
        model.jnt_actfrcrange[:] = nominal.jnt_actfrcrange * s
    if s == 1.0 and not (
        np.array_equal(model.actuator_gainprm, nominal.gainprm)
        and np.array_equal(model.actuator_biasprm, nominal.biasprm)
    ):
        model.actuator_gainprm[:] = nominal.gainprm
        model.actuator_biasprm[:] = nominal.biasprm


def quat_yaw(quat_wxyz: np.ndarray) -> float:
    """Heading (yaw about world z, rad) of an orientation (w, x, y, z)."""
    w, x, y, z = quat_wxyz
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def push_force(
    perturbation: Perturbation, base_quat: np.ndarray, calls: int, call_period: float
) -> np.ndarray:
    """(3,) world force [N] of the push, directed by the heading of ``base_quat`` (w, x, y, z), spread over
    ``calls`` policy calls of ``call_period`` [s]."""
    angle = quat_yaw(base_quat) + perturbation.push_direction
    size = perturbation.push_impulse / (calls * call_period)
    return np.array([size * math.cos(angle), size * math.sin(angle), 0.0])


@dataclass(frozen=True)
class Sensed:
    """What a controller's input is built from at one call: the sensor reading and the privileged base
    pose (world pelvis position [m], orientation (w, x, y, z))."""

    reading: SensorReading
    base_pos: np.ndarray
    base_quat: np.ndarray


class ObservationChannel:
    """Noise and latency between the simulator's state and the controller, for one episode.

    Args:
        perturbation: its ``obs_noise_std`` and ``obs_latency`` are used.
        seed: the episode seed (None = 0); the noise generator is seeded with (seed, NOISE_SEED_TAG).
        ang_vel_scale, joint_vel_scale: the observation's scales of angular and joint velocity (1).
    """

    def __init__(
        self, perturbation: Perturbation, seed: int | None, ang_vel_scale: float, joint_vel_scale: float
    ) -> None:
        self.sigma = perturbation.obs_noise_std
        self.latency = perturbation.obs_latency
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed or 0), NOISE_SEED_TAG]))
        self.gyro_std = self.sigma / ang_vel_scale
        self.qd_std = self.sigma / joint_vel_scale
        self._previous: Sensed | None = None

    @property
    def passthrough(self) -> bool:
        """Whether the channel changes nothing."""
        return self.sigma == 0.0 and self.latency == 0

    def __call__(self, true: Sensed) -> Sensed:
        """The controller's view of one call from the ``true`` values of that call (call once per call)."""
        seen = self._noised(true) if self.sigma > 0.0 else true
        if self.latency == 0:
            return seen
        previous, self._previous = self._previous, seen
        return seen if previous is None else previous

    def _noised(self, true: Sensed) -> Sensed:
        r = true.reading
        n = self.rng.standard_normal(6 + r.q_sdk.shape[0] + r.qd_sdk.shape[0])
        nq = r.q_sdk.shape[0]
        quat = r.quat_wxyz.copy()
        mujoco.mju_quatIntegrate(quat, n[0:3] * self.sigma, 1.0)  # body-frame rotation, normalised
        reading = SensorReading(
            quat_wxyz=quat,
            gyro_body=r.gyro_body + n[3:6] * self.gyro_std,
            q_sdk=r.q_sdk + n[6 : 6 + nq] * self.sigma,
            qd_sdk=r.qd_sdk + n[6 + nq :] * self.qd_std,
        )
        return Sensed(reading, true.base_pos, true.base_quat)
