"""Episode protocol of the study: termination and success rules and the episode metrics.

Termination is checked on the post-step state of every policy call, in this order:

* ``domain``: the ground-relative pelvis height is not finite (the pelvis left the terrain's valid
  height-query domain, e.g. the rough heightfield's extent);
* ``height``: ground-relative pelvis height < 0.4 m;
* ``orientation``: |roll| > 1 rad or |pitch| > 1 rad (ZYX Euler angles of the base).

Success (:func:`is_success`): no termination within the 600 calls and world-x displacement >= 0.7 v T.

E_v (supplement): ``sqrt(mean_t[(v_x,t - v)^2 + v_y,t^2])`` over the non-terminated post-step states, where
(v_x, v_y) is the base linear velocity rotated into the **yaw (heading) frame**: the world-frame velocity of
the pelvis rotated by minus the base yaw about world z (planar, independent of roll and pitch).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from fly_g1_sim.typed_config import load

TERMINATION_DOMAIN = "domain"
TERMINATION_HEIGHT = "height"
TERMINATION_ORIENTATION = "orientation"


@dataclass(frozen=True)
class Protocol:
    """Protocol constants from ``config/protocol.yaml``."""

    speeds: tuple[float, ...]
    yaw_offsets: tuple[float, ...]
    duration_s: float
    policy_calls: int
    success_factor: float
    min_height: float
    max_tilt: float

    def required_displacement(self, speed: float) -> float:
        """Minimum world-x displacement (m) for success at command ``speed`` (m/s)."""
        return self.success_factor * speed * self.duration_s


@functools.lru_cache(maxsize=2)
def load_protocol(config_name: str = "protocol") -> Protocol:
    """Read :class:`Protocol` from config."""
    cfg = load(config_name)
    return Protocol(
        speeds=tuple(float(v) for v in cfg.speeds),
        yaw_offsets=tuple(float(v) for v in cfg.yaw_offsets),
        duration_s=float(cfg.duration_s),
        policy_calls=int(cfg.policy_calls),
        success_factor=float(cfg.success_factor),
        min_height=float(cfg.termination.min_height),
        max_tilt=float(cfg.termination.max_tilt),
    )


def roll_pitch_yaw(quat_wxyz: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) in rad of a (w, x, y, z) body -> world quaternion."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) in rad wrapped to [-pi, pi) (arrays elementwise)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def check_termination(height_rel: float, roll: float, pitch: float, protocol: Protocol) -> str | None:
    """Termination type for one post-step state, or None.

    Args:
        height_rel: pelvis height above the ground under it (m); NaN outside the height-query domain.
        roll, pitch: base Euler angles (rad).
    """
    if not math.isfinite(height_rel):
        return TERMINATION_DOMAIN
    if height_rel < protocol.min_height:
        return TERMINATION_HEIGHT
    if abs(roll) > protocol.max_tilt or abs(pitch) > protocol.max_tilt:
        return TERMINATION_ORIENTATION
    return None


def is_success(terminated: bool, calls: int, full_calls: int, displacement: float, required: float) -> bool:
    """The study's success rule: no termination, at least ``full_calls`` policy calls made (``calls`` were),
    and world-x displacement ``displacement`` [m] >= ``required`` [m] (:meth:`Protocol.required_displacement`
    for the study's episodes)."""
    return not terminated and calls >= full_calls and displacement >= required


def heading_frame_velocity(lin_vel_world: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(n, 2) planar velocity (v_x, v_y) in the yaw frame from (n, 3) world velocities and (n,) yaw (rad)."""
    v = np.atleast_2d(lin_vel_world)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]], axis=-1)


def velocity_rmse(planar_velocity: np.ndarray, speed: float) -> float:
    """E_v (m/s) over the given (K, 2) non-terminated post-step planar velocities; NaN when K = 0."""
    v = np.asarray(planar_velocity, dtype=np.float64).reshape(-1, 2)
    if len(v) == 0:
        return float("nan")
    return float(np.sqrt(np.mean((v[:, 0] - speed) ** 2 + v[:, 1] ** 2)))


@dataclass(frozen=True)
class EpisodeMetrics:
    """Outcome of one episode."""

    success: bool
    terminated: bool
    termination_type: str | None
    termination_time: float | None
    """Simulation time (s) of the terminating post-step state."""
    steps: int
    """Policy calls executed (600 for a full episode)."""
    forward_displacement: float
    """World-x displacement of the pelvis (m), final minus spawn."""
    lateral_displacement: float
    """World-y displacement of the pelvis (m), final minus spawn."""
    velocity_rmse: float
    """E_v (m/s)."""
    required_displacement: float


def episode_metrics(
    base_pos: np.ndarray,
    planar_velocity: np.ndarray,
    termination_type: str | None,
    termination_time: float | None,
    steps: int,
    speed: float,
    protocol: Protocol,
) -> EpisodeMetrics:
    """Metrics from a state trajectory.

    Args:
        base_pos: (steps + 1, 3) pelvis positions, spawn first.
        planar_velocity: (steps, 2) yaw-frame planar velocities of the post-step states.
        termination_type / termination_time: from :func:`check_termination` at the last step, or None.
        steps: policy calls executed.
        speed: commanded forward speed v (m/s).
    """
    dx = float(base_pos[-1, 0] - base_pos[0, 0])
    dy = float(base_pos[-1, 1] - base_pos[0, 1])
    valid = steps - (1 if termination_type is not None else 0)
    required = protocol.required_displacement(speed)
    success = is_success(termination_type is not None, steps, protocol.policy_calls, dx, required)
    return EpisodeMetrics(
        success=success,
        terminated=termination_type is not None,
        termination_type=termination_type,
        termination_time=termination_time,
        steps=steps,
        forward_displacement=dx,
        lateral_displacement=dy,
        velocity_rmse=velocity_rmse(planar_velocity[:valid], speed),
        required_displacement=required,
    )
