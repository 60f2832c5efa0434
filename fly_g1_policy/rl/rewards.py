"""R1's reward terms, one function each, configured by ``config/rl.yaml`` ``rewards`` (per policy call).

Every term ``func(q, **params)`` reads a :class:`StepQuantities` of the post-step state, of one env or of
a batch of envs (a leading env axis), and the parameters its config entry gives
(``{weight, params}``: :class:`RewardTermCfg`); the total is sum(weight * func(q, **params)).
The foot terms (:data:`FOOT_TERMS`) read
:mod:`fly_g1_policy.rl.feet` quantities, found with the thresholds of ``rl.yaml`` ``feet``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class StepQuantities:
    """Post-step quantities of one call (heading frame = world rotated by minus the base yaw). Shapes are
    those of one env; with a leading env axis (N, ...) every term gives one value per env."""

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
    foot_contact: np.ndarray = field(default_factory=lambda: np.ones(2, dtype=bool))
    """(2,) bool per side (left, right): touching anything."""
    foot_stumble: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    """(2,) bool: a contact with a near-vertical face (riser, block side)."""
    foot_clearance: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """(2,) m: lowest foot point above the highest ground under it or just ahead of it."""
    foot_rise: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """(2,) m: ground just ahead of the foot minus the ground under it (a riser ahead when positive)."""
    v_start: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """(3,) base linear velocity in the start-heading frame: world rotated by minus the episode's initial
    base yaw (m/s)."""
    yaw_drift: float = 0.0
    """rad, wrapped to [-pi, pi): base yaw now minus base yaw at the episode start."""
    swing_weight: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """(2,) per side in [0, 1]: how far into its swing the gait clock has the foot (1 at mid-swing)."""
    foot_force: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    """(2, 3) N per side: world-frame contact force on the foot."""
    shin_contacts: np.ndarray = field(default_factory=lambda: np.zeros(()))
    """contacts of the shins (``feet.shin_geoms``) with the terrain."""


def _planar_tracking(v: np.ndarray, q: StepQuantities, sigma: float) -> np.ndarray:
    err = (v[..., 0] - q.command[..., 0]) ** 2 + (v[..., 1] - q.command[..., 1]) ** 2
    return np.exp(-err / sigma**2)


def tracking_lin_vel(q: StepQuantities, sigma: float) -> np.ndarray:
    """exp(-|v_xy - v*|^2 / sigma^2) in the heading frame; ``sigma`` in m/s."""
    return _planar_tracking(q.v_heading, q, sigma)


def tracking_lin_vel_start(q: StepQuantities, sigma: float) -> np.ndarray:
    """exp(-|v_xy - v*|^2 / sigma^2) (``sigma`` in m/s) in the start-heading frame: the command held along
    the direction the episode started in, which is what the study's progress along x measures. Turning by
    an angle d costs |v*| sin d sideways and |v*| (1 - cos d) forward, so it matters in proportion to the
    speed; standing still earns what it earns in :func:`tracking_lin_vel`."""
    return _planar_tracking(q.v_start, q, sigma)


def tracking_yaw_rate(q: StepQuantities, sigma: float) -> np.ndarray:
    """exp(-(w_z - w*)^2 / sigma^2); ``sigma`` in rad/s."""
    return np.exp(-((q.w_body[..., 2] - q.command[..., 2]) ** 2) / sigma**2)


def lin_vel_z(q: StepQuantities) -> np.ndarray:
    return q.v_heading[..., 2] ** 2


def ang_vel_xy(q: StepQuantities) -> np.ndarray:
    return q.w_body[..., 0] ** 2 + q.w_body[..., 1] ** 2


def orientation(q: StepQuantities) -> np.ndarray:
    return q.gravity_body[..., 0] ** 2 + q.gravity_body[..., 1] ** 2


def torques(q: StepQuantities) -> np.ndarray:
    return np.sum(q.torques * q.torques, axis=-1)


def action_rate(q: StepQuantities) -> np.ndarray:
    d = q.action15 - q.prev_action15
    return np.sum(d * d, axis=-1)


def feet_stumble(q: StepQuantities) -> np.ndarray:
    """Sides whose foot meets a vertical face (0, 1 or 2): the toe catching a riser (a swing foot that
    clears about 7 cm against 10 cm risers) is how a walker falls on stairs."""
    return np.count_nonzero(q.foot_stumble, axis=-1).astype(float)


def riser_clearance(q: StepQuantities, rise_min: float, margin: float) -> np.ndarray:
    """Summed shortfall (m) of swing feet below ``margin`` (m above the riser top) over a riser just ahead
    (ground ahead higher than under the foot by more than ``rise_min``, m); zero on level ground, so it
    shapes only the steps that need a higher swing."""
    swing = ~np.asarray(q.foot_contact, dtype=bool)
    riser = np.asarray(q.foot_rise) > rise_min
    clear = np.asarray(q.foot_clearance, dtype=float)
    clear = np.where(np.isnan(clear), margin, clear)  # outside the domain: no shortfall
    short = np.maximum(0.0, margin - clear)
    return np.sum(np.where(swing & riser, short, 0.0), axis=-1)


def swing_clearance(q: StepQuantities, target: float) -> np.ndarray:
    """Swing-weighted shortfall (m) of each foot's clearance below ``target`` (m). The clearance is
    terrain-relative (above the highest ground under the foot or just ahead of its toe), so ahead of a
    riser the target is the riser top plus ``target``; on level ground it asks the usual swing."""
    clear = np.asarray(q.foot_clearance, dtype=float)
    clear = np.where(np.isnan(clear), target, clear)  # outside the domain: no shortfall
    return np.sum(np.asarray(q.swing_weight) * np.maximum(0.0, target - clear), axis=-1)


def feet_swing_height(q: StepQuantities, apex: float, sigma: float, plateau: float = 1.0) -> np.ndarray:
    """Phase-based swing-height tracking (the ``feet_phase`` form): per side in swing (gait-clock weight
    w > 0), exp(-(c - h)^2 / sigma^2) with the wanted height h = apex min(1, w / plateau), summed over the
    sides; c is the foot's terrain-relative clearance (above the highest ground under it or just ahead of
    its toe), so ``apex`` (m) is measured from the riser top where one is ahead. ``plateau`` in (0, 1]: 1
    follows the clock's sine swing; smaller values ask for the apex over more of the swing (lift early,
    carry high, land late), which a foot that cannot see where the riser is needs. ``sigma`` in m; stance
    sides and feet outside the height-query domain earn 0."""
    w = np.asarray(q.swing_weight, dtype=float)
    clear = np.asarray(q.foot_clearance, dtype=float)
    want = apex * np.minimum(1.0, w / plateau)
    k = np.exp(-((np.nan_to_num(clear) - want) ** 2) / sigma**2)
    return np.sum(np.where((w > 0.0) & np.isfinite(clear), k, 0.0), axis=-1)


def feet_stumble_force(q: StepQuantities, ratio: float) -> np.ndarray:
    """Sides (0, 1 or 2) whose horizontal contact force exceeds ``ratio`` times its vertical force: the
    foot pushes against a face (a riser) rather than standing on a tread (legged_gym's stumble rule)."""
    f = np.asarray(q.foot_force, dtype=float)
    horizontal = np.hypot(f[..., 0], f[..., 1])
    return np.count_nonzero(horizontal > ratio * np.abs(f[..., 2]), axis=-1).astype(float)


def shin_contact(q: StepQuantities) -> np.ndarray:
    """Contacts of the shins with the terrain (a knee or shin against a riser or a step edge)."""
    return np.asarray(q.shin_contacts, dtype=float)


def heading_drift(q: StepQuantities) -> np.ndarray:
    """Squared yaw drift (rad^2) since the episode start. The command is body-frame (v, 0, 0) and the
    study scores progress along world x, so a policy that turns steadily loses forward progress and walks
    out of the corridor; the heading-frame tracking terms cannot see that."""
    return np.asarray(q.yaw_drift) ** 2


def heading(q: StepQuantities, sigma: float) -> np.ndarray:
    """exp(-yaw_drift^2 / sigma^2) (``sigma`` in rad): the bounded, positive form of :func:`heading_drift`
    (a penalty that grows past what the tracking terms earn makes ending the episode early pay; a positive
    kernel never does)."""
    return np.exp(-(np.asarray(q.yaw_drift) ** 2) / sigma**2)


def alive(q: StepQuantities) -> np.ndarray:
    return 1.0 - np.asarray(q.terminated, dtype=float)


def termination(q: StepQuantities) -> np.ndarray:
    return np.asarray(q.terminated, dtype=float)


TERMS = {
    f.__name__: f
    for f in (
        tracking_lin_vel, tracking_lin_vel_start, tracking_yaw_rate, lin_vel_z, ang_vel_xy, orientation,
        torques, action_rate, alive, termination, feet_stumble, riser_clearance, swing_clearance,
        heading_drift, heading, feet_swing_height, feet_stumble_force, shin_contact,
    )
}  # fmt: skip


FOOT_TERMS = (
    "feet_stumble", "riser_clearance", "swing_clearance", "feet_swing_height", "feet_stumble_force",
    "shin_contact",
)  # fmt: skip
SWING_TERMS = ("swing_clearance", "feet_swing_height")
"""Terms that read the gait clock's swing weight (they need ``feet.swing_phase_offset``)."""


@dataclass(frozen=True)
class RewardTermCfg:
    """One weighted term: ``weight * func(q, **params)`` per call."""

    func: Callable[..., np.ndarray]
    weight: float
    params: dict[str, float] = field(default_factory=dict)


def reward_terms(config: Mapping[str, Any]) -> dict[str, RewardTermCfg]:
    """The terms of ``rl.yaml`` ``rewards`` (name -> an entry with ``weight`` and ``params``), in config
    order. A name :data:`TERMS` lacks, params the term's function does not take, or a missing param that
    has no default are errors."""
    out = {}
    for name, entry in config.items():
        if name not in TERMS:
            raise ValueError(f"rl.yaml rewards: unknown terms {[name]} (known: {sorted(TERMS)})")
        func = TERMS[name]
        sig = [p for n, p in inspect.signature(func).parameters.items() if n != "q"]
        want = [p.name for p in sig]
        need = [p.name for p in sig if p.default is inspect.Parameter.empty]
        params = {k: float(v) for k, v in (entry.params or {}).items()}
        if not set(need) <= set(params) <= set(want):
            raise ValueError(
                f"rl.yaml rewards.{name}: params must be {need} (optional: "
                f"{sorted(set(want) - set(need))}), got {sorted(params)}"
            )
        out[name] = RewardTermCfg(func, float(entry.weight), params)
    return out


class Reward:
    """The weighted sum of the configured terms."""

    def __init__(self, terms: dict[str, RewardTermCfg]) -> None:
        self.terms = terms

    @property
    def weights(self) -> dict[str, float]:
        """Weight of each configured term."""
        return {k: t.weight for k, t in self.terms.items()}

    @property
    def needs_feet(self) -> bool:
        """Whether a foot term is weighted (the env reads the contacts only then)."""
        return any(self.weights.get(k, 0.0) != 0.0 for k in FOOT_TERMS)

    def __call__(self, q: StepQuantities) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(total, weighted value of each term with a nonzero weight): per env for quantities with a
        leading env axis, 0-d for one env's."""
        parts = {k: t.weight * t.func(q, **t.params) for k, t in self.terms.items() if t.weight != 0.0}
        total = np.zeros(np.shape(q.terminated))
        for v in parts.values():
            total = total + v
        return total, parts
