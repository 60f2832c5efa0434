"""Per-episode measures beyond the study's: mechanical cost of transport, action smoothness, yaw drift.

All are computed from the episode arrays of :mod:`fly_g1_study.records` at the 50 Hz call rate:
    cost_of_transport = sum_t sum_j |tau_tj qd_(t+1)j| dt / (m g dx)   (dimensionless; None if dx <= 0)
        tau: actuator forces at the end of call t (N m), qd: joint velocities after the call (rad/s),
        dt = 1 / policy_hz, m = robot mass (kg), g = 9.81 m/s^2, dx = forward displacement (m).
        A 50 Hz sample of the 1 kHz power: an estimate, comparable between controllers here.
    action_smoothness = mean_(t >= 1) mean_(k in policy joints) (q*_tk - q*_(t-1)k)^2   (rad^2 per call)
    yaw_drift = yaw(final) - yaw(spawn), wrapped to (-pi, pi]   (rad)
"""

from __future__ import annotations

import functools

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.episode import roll_pitch_yaw, wrap_angle

GRAVITY = 9.81


def cost_of_transport(
    actuator_force: np.ndarray, qd: np.ndarray, forward_displacement: float, mass: float, policy_hz: float
) -> float | None:
    """Mechanical CoT; ``actuator_force`` (S, 29), ``qd`` (S + 1, 29)."""
    if forward_displacement <= 0 or len(actuator_force) == 0:
        return None
    power = np.abs(actuator_force * qd[1 : len(actuator_force) + 1]).sum(axis=1)  # (S,) W
    work = float(power.sum()) / policy_hz
    return work / (mass * GRAVITY * forward_displacement)


def action_smoothness(targets: np.ndarray) -> float | None:
    """Mean squared per-call change of the 15 policy-joint targets; ``targets`` (S, 29) SDK order."""
    if len(targets) < 2:
        return None
    q = targets[:, joints.POLICY_SDK_INDEX]
    return float(np.mean(np.diff(q, axis=0) ** 2))


def quat_yaw(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N,) yaw (rad) of (N, 4) or (4,) quaternions w x y z."""
    q = np.atleast_2d(np.asarray(quat_wxyz, dtype=np.float64))
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_drift(base_quat: np.ndarray) -> float:
    """Final minus initial yaw (rad), wrapped; ``base_quat`` (S + 1, 4) w x y z."""
    y0 = roll_pitch_yaw(base_quat[0])[2]
    y1 = roll_pitch_yaw(base_quat[-1])[2]
    return float(wrap_angle(y1 - y0))


def extra_measures(
    arrays: dict[str, np.ndarray], forward_displacement: float, mass: float, policy_hz: float
) -> dict[str, float | None]:
    """The three measures of a record's arrays (both back ends use this one function)."""
    return {
        "cost_of_transport": cost_of_transport(
            arrays["actuator_force"], arrays["qd"], forward_displacement, mass, policy_hz
        ),
        "action_smoothness": action_smoothness(arrays["targets"]),
        "yaw_drift": yaw_drift(arrays["base_quat"]),
    }


@functools.lru_cache(maxsize=1)
def robot_mass() -> float:
    """Total mass (kg) of the contract robot (flat-terrain model; compiled once per process)."""
    from fly_g1_sim.robot import build_model, subtree_mass
    from fly_g1_sim.terrain import make_terrain

    return subtree_mass(build_model(make_terrain("flat"))[0])
