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

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from fly_g1_sim.robot import ModelIndex, capsule_ends, foot_contact_sides, geom_sides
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
    force: np.ndarray
    """(2, 3) N: world-frame contact force on the side's capsules (sum over their contacts)."""
    shin_contacts: int
    """contacts of the ``shin_geoms`` with anything outside the robot."""


class Feet:
    """Reads :class:`FootState` from one simulator's model/data (rebuilt when the model changes); the foot
    capsules and their sides are those of :class:`fly_g1_sim.robot.ModelIndex`, read with
    :func:`fly_g1_sim.robot.foot_contact_sides` and :func:`~fly_g1_sim.robot.capsule_ends`
    (:func:`contacts_and_ends` for many simulators at once)."""

    def __init__(self, model: mujoco.MjModel, index: ModelIndex, shin_geoms: Sequence[str] = ()) -> None:
        """``shin_geoms``: names of the collision geoms :func:`shin_contacts` counts (e.g. the shins)."""
        self.model = model
        self.index = index
        side = np.asarray(index.foot_side)
        rows = [np.flatnonzero(side == s) for s in (0, 1)]
        if len(rows[0]) == 0 or len(rows[0]) != len(rows[1]) or len(rows[0]) + len(rows[1]) != len(side):
            raise ValueError(f"foot capsules must be as many on the left as on the right, got {side}")
        self._k = len(rows[0])
        self.geoms = np.asarray(index.foot_geoms, dtype=np.intp)[np.concatenate(rows)]
        """(n_capsules,) geom ids of the foot capsules, left side first."""
        self.radius = model.geom_size[self.geoms, 0]
        """(n_capsules,) m."""
        self.half_length = model.geom_size[self.geoms, 1]
        """(n_capsules,) m."""
        self.sides = geom_sides(model.ngeom, index)
        """(ngeom,) :func:`fly_g1_sim.robot.geom_sides` of the model."""
        self._n = np.arange(len(self.geoms))
        self._lr = np.arange(2)
        self.shins = np.zeros(model.ngeom, dtype=bool)
        """(ngeom,) the geoms :func:`shin_contacts` counts."""
        for name in shin_geoms:
            self.shins[model.geom(name).id] = True
        self.robot = np.zeros(model.ngeom, dtype=bool)
        """(ngeom,) the geoms of the robot's own body tree (read only with ``shin_geoms``)."""
        if len(shin_geoms):
            self.robot = model.body_rootid[model.geom_bodyid] == model.body_rootid[index.pelvis_body]

    def read(
        self, data: mujoco.MjData, terrain: TerrainInstance, yaw: float, lookahead: float, max_normal_z: float
    ) -> FootState:
        """``yaw``: base heading (rad); ``lookahead`` (m) along it; ``max_normal_z``: stumble threshold."""
        contact, stumble, ends = contacts_and_ends([self], [data], max_normal_z)
        low, pts = self.points(ends, np.array([yaw]), lookahead)
        ground = np.asarray(terrain.ground_height(pts[0, :, 0], pts[0, :, 1]), dtype=float)
        clearance, rise = clearance_and_rise(low, ground[None])
        return FootState(
            contact=contact[0], stumble=stumble[0], clearance=clearance[0], rise=rise[0],
            force=side_forces([self], [data])[0], shin_contacts=int(shin_contacts([self], [data])[0]),
        )  # fmt: skip

    def points(self, ends: np.ndarray, yaw: np.ndarray, lookahead: float) -> tuple[np.ndarray, np.ndarray]:
        """For N bodies' capsule ends (N, n_capsules, 2, 3) and headings (N,) rad: the lowest foot point
        height per side (N, 2) m and the ground query points (N, 4, 2): under that point (left, right),
        then ``lookahead`` ahead of the toe, the end farthest along the heading (left, right)."""
        nb, k = ends.shape[0], self._k
        b = np.arange(nb)[:, None]
        heading = np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)  # (N, 2)
        lows = ends[b, self._n, np.argmin(ends[:, :, :, 2], axis=2)]  # (N, n, 3) the lower end of each
        low_z = (lows[:, :, 2] - self.radius).reshape(nb, 2, k)  # lowest point of each capsule, per side
        lowest = np.argmin(low_z, axis=2)  # (N, 2)
        under = lows.reshape(nb, 2, k, 3)[b, self._lr, lowest, :2]  # (N, 2, 2)
        xy = ends.reshape(nb, 2, 2 * k, 3)[..., :2]  # each side's capsule ends
        along = np.einsum("bsjc,bc->bsj", xy, heading)
        front = xy[b, self._lr, np.argmax(along, axis=2)]  # (N, 2, 2)
        pts = np.concatenate([under, front + heading[:, None, :] * lookahead], axis=1)
        return low_z[b, self._lr, lowest], pts


def contacts_and_ends(
    readers: Sequence[Feet], datas: Sequence[mujoco.MjData], max_normal_z: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For N simulators (each its model's reader and its data, after forward kinematics): per side (N, 2)
    touching anything, (N, 2) touching a face with |n_z| < ``max_normal_z``, and the world centres of both
    end spheres of each foot capsule (N, n_capsules, 2, 3) m, left side first."""
    n, m = len(readers), len(readers[0].geoms)
    xmat, xpos, half = np.empty((n, m, 9)), np.empty((n, m, 3)), np.empty((n, m))
    sides, normal_z = [], []
    for i, (r, d) in enumerate(zip(readers, datas, strict=True)):
        xmat[i], xpos[i], half[i] = d.geom_xmat[r.geoms], d.geom_xpos[r.geoms], r.half_length
        sides.append(foot_contact_sides(d, r.index, r.sides))
        normal_z.append(d.contact.frame[: d.ncon, 2])  # frame[0:3] is the contact normal
    side = np.concatenate(sides)  # (n_contacts, 2) geom1, geom2; -1: not a foot geom
    key = side + 1 + 3 * np.repeat(np.arange(n), [len(s) for s in sides])[:, None]
    steep = np.abs(np.concatenate(normal_z)) < max_normal_z
    contact = np.bincount(key.ravel(), minlength=3 * n).reshape(n, 3)[:, 1:] > 0
    stumble = np.bincount(key[steep].ravel(), minlength=3 * n).reshape(n, 3)[:, 1:] > 0
    return contact, stumble, capsule_ends(xmat, xpos, half)


def clearance_and_rise(low: np.ndarray, ground: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(clearance, rise), each (N, 2) m, from the lowest foot points (N, 2) and the ground at the query
    points of :meth:`Feet.points` (N, 4): clearance above the higher of under and ahead; rise = ahead -
    under."""
    g = ground.reshape(-1, 2, 2)
    return low - np.max(g, axis=1), g[:, 1] - g[:, 0]


def side_forces(readers: Sequence[Feet], datas: Sequence[mujoco.MjData]) -> np.ndarray:
    """(N, 2, 3) N: world-frame contact force on each side's foot capsules (left, right) of N simulators,
    summed over their contacts (MuJoCo's contact force acts from geom1 on geom2 along the contact frame)."""
    out = np.zeros((len(readers), 2, 3))
    f6 = np.zeros(6)
    for i, (r, d) in enumerate(zip(readers, datas, strict=True)):
        sides = foot_contact_sides(d, r.index, r.sides)
        for c in np.flatnonzero((sides >= 0).any(axis=1)):
            mujoco.mj_contactForce(r.model, d, int(c), f6)
            world = d.contact.frame[c].reshape(3, 3).T @ f6[:3]  # on geom2
            s1, s2 = sides[c]
            if s2 >= 0:
                out[i, s2] += world
            if s1 >= 0:
                out[i, s1] -= world
    return out


def shin_contacts(readers: Sequence[Feet], datas: Sequence[mujoco.MjData]) -> np.ndarray:
    """(N,) contacts between a reader's shin geoms and any geom outside the robot, per simulator."""
    out = np.zeros(len(readers))
    for i, (r, d) in enumerate(zip(readers, datas, strict=True)):
        g = d.contact.geom[: d.ncon]
        shin, robot = r.shins[g], r.robot[g]
        out[i] = np.count_nonzero((shin[:, 0] & ~robot[:, 1]) | (shin[:, 1] & ~robot[:, 0]))
    return out
