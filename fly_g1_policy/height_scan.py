"""R1's privileged terrain input: ground heights on a grid around the pelvis (``config/r1.yaml``).

The grid lies in the yaw (heading) frame: it turns with the robot's heading but not with roll or pitch.
Heights come from the terrain's own ground-height query (:meth:`fly_g1_sim.terrain.TerrainInstance.
ground_height`), the one shared by termination, training and evaluation.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from fly_g1_sim.typed_config import load


class HeightScan:
    """``(n,)`` scaled height samples for a pelvis pose; n = len(x) * len(y) (187 for the study grid)."""

    def __init__(self, config_name: str = "r1") -> None:
        cfg = load(config_name).height_scan
        x0, x1, nx = cfg.x
        y0, y1, ny = cfg.y
        gx, gy = np.meshgrid(np.linspace(x0, x1, int(nx)), np.linspace(y0, y1, int(ny)), indexing="ij")
        self.points = np.stack([gx.ravel(), gy.ravel()], axis=1)
        """(n, 2) grid points in the yaw frame (m), x outer, y inner."""
        self.offset = float(cfg.offset)
        self.clip = float(cfg.clip)
        self.scale = float(cfg.scale)

    @property
    def size(self) -> int:
        return int(self.points.shape[0])

    def world_points(self, base_pos: np.ndarray, yaw: float) -> np.ndarray:
        """(n, 2) world (x, y) of the grid for pelvis position ``base_pos`` (3,) and heading ``yaw`` (rad)."""
        return self.world_points_many(np.asarray(base_pos)[None], [yaw])[0]

    def world_points_many(self, base_pos: np.ndarray, yaw: list[float]) -> np.ndarray:
        """(N, n, 2) world (x, y) of the grids of N pelvis positions (N, 3) and headings (rad)."""
        c = np.array([math.cos(a) for a in yaw])[:, None]
        s = np.array([math.sin(a) for a in yaw])[:, None]
        px, py = self.points[:, 0], self.points[:, 1]
        w = np.empty((len(yaw), *self.points.shape))
        w[:, :, 0] = base_pos[:, 0:1] + c * px - s * py
        w[:, :, 1] = base_pos[:, 1:2] + s * px + c * py
        return w

    def sample(
        self, base_pos: np.ndarray, yaw: float, ground_height: Callable[[np.ndarray, np.ndarray], np.ndarray]
    ) -> np.ndarray:
        """(n,) float32: clip(pelvis_z - offset - ground, +-clip) * scale; NaN ground (outside) -> +clip."""
        w = self.world_points(base_pos, yaw)
        g = np.asarray(ground_height(w[:, 0], w[:, 1]), dtype=np.float64)
        return self.scaled(np.asarray(base_pos)[None, 2:3], g[None])[0]

    def scaled(self, pelvis_z: np.ndarray, ground: np.ndarray) -> np.ndarray:
        """(N, n) float32 samples from pelvis heights (N, 1) m and the ground heights under the grids (N, n)
        m (NaN outside the query domain: read as +clip)."""
        rel = np.where(np.isfinite(ground), pelvis_z - self.offset - ground, self.clip)
        return (np.minimum(np.maximum(rel, -self.clip), self.clip) * self.scale).astype(np.float32)
