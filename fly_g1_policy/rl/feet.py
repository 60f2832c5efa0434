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
    """Reads :class:`FootState` from one simulator's model/data (rebuilt when the model changes); the foot
    capsules and their sides are those of :class:`fly_g1_sim.robot.ModelIndex`, resolved once here (the
    same arithmetic as :func:`fly_g1_sim.robot.foot_capsule_ends` / ``lowest_foot_points``)."""

    def __init__(self, model: mujoco.MjModel, index: ModelIndex) -> None:
        self.model = model
        self.index = index
        side = np.asarray(index.foot_side)
        rows = [np.flatnonzero(side == s) for s in (0, 1)]
        if len(rows[0]) == 0 or len(rows[0]) != len(rows[1]) or len(rows[0]) + len(rows[1]) != len(side):
            raise ValueError(f"foot capsules must be as many on the left as on the right, got {side}")
        self._k = len(rows[0])
        self._geoms = np.asarray(index.foot_geoms, dtype=np.intp)[np.concatenate(rows)]  # left, then right
        self._side_of = np.full(model.ngeom, -1, dtype=np.intp)
        self._side_of[index.foot_geoms] = side
        self._half_length = model.geom_size[self._geoms, 1][:, None]
        self._radius = model.geom_size[self._geoms, 0]
        self._n = np.arange(len(self._geoms))
        self._lr = np.arange(2)

    def read(
        self, data: mujoco.MjData, terrain: TerrainInstance, yaw: float, lookahead: float, max_normal_z: float
    ) -> FootState:
        """``yaw``: base heading (rad); ``lookahead`` (m) along it; ``max_normal_z``: stumble threshold."""
        n = data.ncon
        con = data.contact
        side = self._side_of[np.concatenate([con.geom1[:n], con.geom2[:n]])] + 1  # 0: not a foot geom
        steep = np.abs(con.frame[:n, 2]) < max_normal_z  # frame[0:3] is the normal
        contact = np.bincount(side, minlength=3)[1:] > 0
        stumble = np.bincount(side[np.concatenate([steep, steep])], minlength=3)[1:] > 0
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        g, k, lr = self._geoms, self._k, self._lr
        axis = data.geom_xmat[g][:, 2::3] * self._half_length  # capsule axis (z column) x half length
        centre = data.geom_xpos[g]
        ends = np.stack([centre + axis, centre - axis], axis=1)  # (n, 2, 3) capsule end centres
        lows = ends[self._n, np.argmin(ends[:, :, 2], axis=1)]  # (n, 3) lower end centre
        low_z = (lows[:, 2] - self._radius).reshape(2, k)  # lowest point of each capsule, per side
        lowest = np.argmin(low_z, axis=1)
        xy = ends.reshape(2, 2 * k, 3)[:, :, :2]  # the side's capsule ends
        front = xy[lr, np.argmax(xy @ heading, axis=1)]  # the end farthest along the heading
        pts = np.concatenate([lows.reshape(2, k, 3)[lr, lowest, :2], front + heading * lookahead])
        ground = np.asarray(terrain.ground_height(pts[:, 0], pts[:, 1]), dtype=float).reshape(2, 2)
        clearance = low_z[lr, lowest] - np.max(ground, axis=0)
        return FootState(contact=contact, stumble=stumble, clearance=clearance, rise=ground[1] - ground[0])
