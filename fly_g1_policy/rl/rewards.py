"""R1's reward terms, one function each, weighted by ``config/rl.yaml`` ``rewards`` (per policy call).

Every term reads a :class:`StepQuantities` of the post-step state; the total is sum(weight * term).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepQuantities:
    """Post-step quantities of one call (heading frame = world rotated by minus the base yaw)."""

    v_heading: np.ndarray
    """(3,) base linear velocity in the heading frame (m/s)."""
    w_body: np.ndarray
    """(3,) body-frame angular velocity (rad/s)."""
    gravity_body: np.ndarray
    """(3,) projected gravity (unit vector in the body frame)."""
    command: np.ndarray
    """(3,) (vx, vy, yaw rate) command."""
    torques: np.ndarray
    """(29,) actuator forces of the last substep (N m)."""
    action15: np.ndarray
    prev_action15: np.ndarray
    terminated: bool
    sigma: float


def tracking_lin_vel(q: StepQuantities) -> float:
    err = (q.v_heading[0] - q.command[0]) ** 2 + (q.v_heading[1] - q.command[1]) ** 2
    return float(np.exp(-err / q.sigma**2))


def tracking_yaw_rate(q: StepQuantities) -> float:
    return float(np.exp(-((q.w_body[2] - q.command[2]) ** 2) / q.sigma**2))


def lin_vel_z(q: StepQuantities) -> float:
    return float(q.v_heading[2] ** 2)


def ang_vel_xy(q: StepQuantities) -> float:
    return float(q.w_body[0] ** 2 + q.w_body[1] ** 2)


def orientation(q: StepQuantities) -> float:
    return float(q.gravity_body[0] ** 2 + q.gravity_body[1] ** 2)


def torques(q: StepQuantities) -> float:
    return float(np.dot(q.torques, q.torques))


def action_rate(q: StepQuantities) -> float:
    d = q.action15 - q.prev_action15
    return float(np.dot(d, d))


def alive(q: StepQuantities) -> float:
    return 0.0 if q.terminated else 1.0


def termination(q: StepQuantities) -> float:
    return 1.0 if q.terminated else 0.0


TERMS = {
    f.__name__: f
    for f in (
        tracking_lin_vel, tracking_yaw_rate, lin_vel_z, ang_vel_xy, orientation, torques, action_rate, alive,
        termination,
    )
}  # fmt: skip


class Reward:
    """The weighted sum of the configured terms; unknown names are a config error."""

    def __init__(self, weights: dict[str, float]) -> None:
        unknown = sorted(set(weights) - set(TERMS))
        if unknown:
            raise ValueError(f"rl.yaml rewards: unknown terms {unknown} (known: {sorted(TERMS)})")
        self.weights = {k: float(v) for k, v in weights.items()}

    def __call__(self, q: StepQuantities) -> tuple[float, dict[str, float]]:
        """(total, per-term weighted values)."""
        parts = {k: w * TERMS[k](q) for k, w in self.weights.items()}
        return float(sum(parts.values())), parts
