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

from fly_g1_sim.robot import ModelIndex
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
    """Reads :class:`FootState` from one simulator's model/data (rebuilt when the model changes)."""

    def __init__(self, model: mujoco.MjModel, index: ModelIndex) -> None:
        self.model = model
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or "" for g in index.foot_geoms]
        self.geoms = np.asarray(index.foot_geoms, dtype=np.intp)
        self.side = np.array([0 if n.startswith("left") else 1 for n in names], dtype=np.intp)
        if set(self.side.tolist()) != {0, 1}:
            raise ValueError(f"foot capsules must name a left and a right side, got {names}")
        self._side_of = dict(zip(self.geoms.tolist(), self.side.tolist(), strict=True))

    def read(
        self, data: mujoco.MjData, terrain: TerrainInstance, yaw: float, lookahead: float, max_normal_z: float
    ) -> FootState:
        """``yaw``: base heading (rad); ``lookahead`` (m) along it; ``max_normal_z``: stumble threshold."""
        contact = np.zeros(2, dtype=bool)
        stumble = np.zeros(2, dtype=bool)
        for i in range(data.ncon):
            c = data.contact[i]
            side = self._side_of.get(int(c.geom1), self._side_of.get(int(c.geom2)))
            if side is None:
                continue
            contact[side] = True
            if abs(float(c.frame[2])) < max_normal_z:  # frame[0:3] is the contact normal
                stumble[side] = True
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        low = np.full(2, np.inf)  # lowest point z per side
        under = np.zeros((2, 2))  # xy of that point
        front = np.zeros((2, 2))  # xy of the capsule end farthest along the heading
        reach = np.full(2, -np.inf)
        m = self.model
        for g, side in zip(self.geoms, self.side, strict=True):
            axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g, 1]
            for end in (data.geom_xpos[g] + axis, data.geom_xpos[g] - axis):
                if end[2] - m.geom_size[g, 0] < low[side]:
                    low[side] = end[2] - m.geom_size[g, 0]
                    under[side] = end[:2]
                if float(heading @ end[:2]) > reach[side]:
                    reach[side] = float(heading @ end[:2])
                    front[side] = end[:2]
        ahead = front + heading * lookahead
        pts = np.concatenate([under, ahead])
        ground = np.asarray(terrain.ground_height(pts[:, 0], pts[:, 1]), dtype=float).reshape(2, 2)
        clearance = low - np.max(ground, axis=0)
        return FootState(contact=contact, stumble=stumble, clearance=clearance, rise=ground[1] - ground[0])
