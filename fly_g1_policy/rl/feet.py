"""Foot quantities of R1's stair reward terms: which feet touch what, and how high a swing foot clears.

Each side (left, right) is the union of its foot collision capsules (``robot.yaml`` foot_geom_prefixes).
A *stumble* is a foot contact whose normal is closer to horizontal than ``max_normal_z`` allows, i.e. the
foot meets a vertical face (a stair riser, a block side) instead of a tread; the friction cone of a tread
contact (and the steepest triangle of the rough heightfield) keeps its normal near vertical. The
*clearance* of a foot is the height of its lowest point above the highest ground under that point or
``lookahead`` ahead of its toe (the capsule end farthest along the base heading): what a swing foot must
clear not to catch the next riser.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from fly_g1_sim.robot import ModelIndex, foot_capsule_ends, foot_contact_sides, lowest_foot_points
from fly_g1_sim.terrain import TerrainInstance


@dataclass(frozen=True)
class FootState:
    """Per side (left, right), after one call."""

    contact: np.ndarray
    """(2,) bool: the side's capsules touch anything (ground or obstacle)."""
    stumble: np.ndarray
    """(2,) bool: one of its contacts has a near-horizontal normal (|n_z| < max_normal_z)."""
    clearance: np.ndarray
    """(2,) m: lowest foot point above the highest ground under it or ``lookahead`` ahead of the toe (NaN
    outside the terrain's height-query domain)."""
    rise: np.ndarray
    """(2,) m: ground ``lookahead`` ahead of the toe minus the ground under the lowest foot point."""


class Feet:
    """Reads :class:`FootState` from one simulator's model/data (rebuilt when the model changes); the foot
    capsules and their sides are those of :class:`fly_g1_sim.robot.ModelIndex`."""

    def __init__(self, model: mujoco.MjModel, index: ModelIndex) -> None:
        self.model = model
        self.index = index
        if set(np.asarray(index.foot_side).tolist()) != {0, 1}:
            raise ValueError(f"foot capsules must have a left and a right side, got {index.foot_side}")

    def read(
        self, data: mujoco.MjData, terrain: TerrainInstance, yaw: float, lookahead: float, max_normal_z: float
    ) -> FootState:
        """``yaw``: base heading (rad); ``lookahead`` (m) along it; ``max_normal_z``: stumble threshold."""
        ix = self.index
        sides = foot_contact_sides(data, ix)  # (ncon, 2)
        steep = np.abs(data.contact.frame[: data.ncon, 2]) < max_normal_z  # frame[0:3] is the normal
        touching = [np.any(sides == s, axis=1) for s in (0, 1)]
        contact = np.array([t.any() for t in touching])
        stumble = np.array([(t & steep).any() for t in touching])
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        ends = foot_capsule_ends(self.model, data, ix)  # (n, 2, 3)
        lows = lowest_foot_points(self.model, data, ix)  # (n, 3)
        low = np.zeros(2)  # lowest point z per side
        under = np.zeros((2, 2))  # xy of that point
        front = np.zeros((2, 2))  # xy of the capsule end farthest along the heading
        for s in (0, 1):
            mine = ix.foot_side == s
            k = np.argmin(lows[mine, 2])
            low[s], under[s] = lows[mine][k, 2], lows[mine][k, :2]
            xy = ends[mine].reshape(-1, 3)[:, :2]
            front[s] = xy[np.argmax(xy @ heading)]
        ahead = front + heading * lookahead
        pts = np.concatenate([under, ahead])
        ground = np.asarray(terrain.ground_height(pts[:, 0], pts[:, 1]), dtype=float).reshape(2, 2)
        clearance = low - np.max(ground, axis=0)
        return FootState(contact=contact, stumble=stumble, clearance=clearance, rise=ground[1] - ground[0])
