"""The study's seven terrain instances, their MuJoCo geometry and the ground-height query.

Geometry comes from ``config/terrains.yaml`` (documented there in full); generation is a pure function of the
config and a seed, so training can draw other seeds while evaluation uses the config's seeds. Summary:

* ``flat``: plane z = 0.
* ``rough``: heightfield over x in [-3, 23] m, |y| <= 3 m, 0.1 m grid, heights iid U[0, 0.06] m for
  x in [1, 17] m (zero in the spawn area and run-out). Its extent is the height-query domain.
* ``uphill`` / ``downhill``: 10 deg ramp over x in [1, 17] m between flat ground and a 2.82 m plateau.
* ``upstairs`` / ``downstairs``: 53 treads of 0.30 m, 0.10 m rise each, from x = 1 m.
* ``discrete_steps``: 0.5 m x 0.5 m blocks over x in [1, 17] m, |y| <= 3 m, tops iid U[0, 0.10] m.

All but ``rough`` have the ground extent x in [-10, 40] m, |y| <= 10 m as their height-query domain; slopes
and stairs span its full width. :meth:`TerrainInstance.ground_height` returns NaN outside the domain and
otherwise the height of the surface MuJoCo collides with: heightfield cells are split along the diagonal from
(x_c, y_r) to (x_{c+1}, y_{r+1}) exactly as MuJoCo triangulates them, and the elevation is rounded to
float32 as MuJoCo stores it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from fly_g1_sim.config import ConfigError
from fly_g1_sim.schemas import TerrainInstanceConfig
from fly_g1_sim.typed_config import load, replace

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Box:
    """A static box: ``center`` (m), ``half_size`` (m), rotated by ``pitch`` (rad) about world y."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    pitch: float = 0.0


@dataclass(frozen=True, eq=False)
class HeightField:
    """A heightfield over ``[x_min, x_max] x [y_min, y_max]``.

    ``data`` (nrow=ny, ncol=nx) float32 in [0, 1], row ``r`` at y_min + r*dy, column ``c`` at x_min + c*dx;
    surface height = ``top * data`` (m). ``base_thickness`` (m) is the solid depth below z = 0.
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    top: float
    data: np.ndarray
    base_thickness: float

    @functools.cached_property
    def _data64(self) -> np.ndarray:
        """``data`` as float64 (exact), converted once."""
        return self.data.astype(np.float64)

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Height (m) on MuJoCo's triangulation; points must lie inside the extent."""
        nrow, ncol = self.data.shape
        gx = (x - self.x_min) / (self.x_max - self.x_min) * (ncol - 1)
        gy = (y - self.y_min) / (self.y_max - self.y_min) * (nrow - 1)
        c = np.minimum(np.maximum(np.floor(gx).astype(np.intp), 0), ncol - 2)
        r = np.minimum(np.maximum(np.floor(gy).astype(np.intp), 0), nrow - 2)
        u, v = gx - c, gy - r
        z = self._data64
        z00, z10, z01, z11 = z[r, c], z[r, c + 1], z[r + 1, c], z[r + 1, c + 1]
        lower = z00 + u * (z10 - z00) + v * (z11 - z10)  # triangle (0,0)-(1,0)-(1,1), u >= v
        upper = z00 + v * (z01 - z00) + u * (z11 - z01)  # triangle (0,0)-(0,1)-(1,1), u < v
        return self.top * np.where(u >= v, lower, upper)


@dataclass(frozen=True)
class TerrainInstance:
    """One terrain: its MuJoCo geometry, spawn point and ground-height query with its valid domain."""

    name: str
    kind: str
    seed: int | None
    spawn_xy: tuple[float, float]
    domain: tuple[float, float, float, float]
    """(x_min, x_max, y_min, y_max) of the valid height-query domain (m)."""
    floor_z: float
    ground_extent: tuple[float, float, float, float]
    boxes: tuple[Box, ...] = ()
    heightfield: HeightField | None = None
    profile: HeightFn | None = field(default=None, repr=False, compare=False)
    """Height (m) inside the domain; ``None`` means the floor plane."""

    def ground_height(self, x: Any, y: Any) -> Any:
        """Ground height (m) under world point(s) ``(x, y)``; NaN outside the domain.

        Accepts scalars (returns a float) or arrays of one shape (returns an array of that shape).
        """
        xa = np.asarray(x, dtype=np.float64)
        ya = np.asarray(y, dtype=np.float64)
        x0, x1, y0, y1 = self.domain
        inside = (xa >= x0) & (xa <= x1) & (ya >= y0) & (ya <= y1)
        if self.heightfield is not None:
            h = self.heightfield.height(xa, ya)
        elif self.profile is not None:
            h = self.profile(xa, ya)
        else:
            h = np.full(np.broadcast(xa, ya).shape, self.floor_z)
        h = np.where(inside, h, np.nan)
        return float(h) if h.ndim == 0 else h

    def add_to_spec(self, spec: mujoco.MjSpec) -> list[mujoco.MjsGeom]:
        """Add this terrain's geoms (named ``<name>_floor``, ``<name>_box_<k>``, ``<name>_hfield``) to the
        world body of ``spec`` and return them, so the caller can set contact properties."""
        world = spec.worldbody
        gx0, gx1, gy0, gy1 = self.ground_extent
        geoms = [
            world.add_geom(
                name=f"{self.name}_floor",
                type=mujoco.mjtGeom.mjGEOM_PLANE,
                pos=[0.5 * (gx0 + gx1), 0.5 * (gy0 + gy1), self.floor_z],
                size=[0.5 * (gx1 - gx0), 0.5 * (gy1 - gy0), 0.5],
                rgba=[0.55, 0.6, 0.65, 1.0],
            )
        ]
        for k, box in enumerate(self.boxes):
            geoms.append(
                world.add_geom(
                    name=f"{self.name}_box_{k}",
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    pos=list(box.center),
                    size=list(box.half_size),
                    quat=[math.cos(0.5 * box.pitch), 0.0, math.sin(0.5 * box.pitch), 0.0],
                    rgba=[0.6, 0.55, 0.45, 1.0],
                )
            )
        if (hf := self.heightfield) is not None:
            nrow, ncol = hf.data.shape
            spec.add_hfield(
                name=f"{self.name}_hfield",
                size=[0.5 * (hf.x_max - hf.x_min), 0.5 * (hf.y_max - hf.y_min), hf.top, hf.base_thickness],
                nrow=nrow,
                ncol=ncol,
                userdata=hf.data.ravel().astype(np.float64).tolist(),
            )
            geoms.append(
                world.add_geom(
                    name=f"{self.name}_hfield",
                    type=mujoco.mjtGeom.mjGEOM_HFIELD,
                    hfieldname=f"{self.name}_hfield",
                    pos=[0.5 * (hf.x_min + hf.x_max), 0.5 * (hf.y_min + hf.y_max), 0.0],
                    rgba=[0.6, 0.55, 0.45, 1.0],
                )
            )
        return geoms


# --------------------------------------------------------------------------------------------- builders


@dataclass(frozen=True)
class _Common:
    """Layout shared by all instances (terrains.yaml top level)."""

    ground_extent: tuple[float, float, float, float]
    box_depth: float
    spawn_xy: tuple[float, float]
    x0: float
    length: float

    @property
    def half_width(self) -> float:
        return self.ground_extent[3]


def _broadcast(h: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``h`` (a function of ``x``) broadcast to the shape of ``x`` and ``y`` together."""
    return h if np.shape(x) == np.shape(y) else np.broadcast_to(h, np.broadcast(x, y).shape)


def _piecewise_x(common: _Common, edges: np.ndarray, levels: np.ndarray) -> tuple[tuple[Box, ...], HeightFn]:
    """Full-width boxes for a height that is constant on ``[edges[k], edges[k+1])`` at ``levels[k]``."""
    w, d = common.half_width, common.box_depth
    boxes = tuple(
        Box(
            center=(0.5 * (a + b), 0.0, 0.5 * (top - d)),
            half_size=(0.5 * (b - a), w, 0.5 * (top + d)),
        )
        for a, b, top in zip(edges[:-1], edges[1:], levels, strict=True)
        if top > 0.0
    )

    def profile(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        k = np.minimum(np.maximum(np.searchsorted(edges, x, side="right") - 1, 0), len(levels) - 1)
        return _broadcast(levels[k], x, y)

    return boxes, profile


def _build_flat(common: _Common, cfg: TerrainInstanceConfig, seed: int | None) -> dict[str, Any]:
    return {}


def _build_slope(common: _Common, cfg: TerrainInstanceConfig, seed: int | None) -> dict[str, Any]:
    angle = math.radians(float(cfg.angle_deg))
    x0, x1, gx0, gx1 = common.x0, common.x0 + common.length, common.ground_extent[0], common.ground_extent[1]
    w, d = common.half_width, common.box_depth
    rise = common.length * math.tan(abs(angle))
    z0, z1 = (0.0, rise) if angle > 0 else (rise, 0.0)
    thick = d + rise  # ramp slab thickness: reaches below z = 0 everywhere along the ramp
    half_len = 0.5 * common.length / math.cos(angle)
    normal = np.array([-math.sin(angle), 0.0, math.cos(angle)])
    mid_top = np.array([0.5 * (x0 + x1), 0.0, 0.5 * (z0 + z1)])
    center = mid_top - 0.5 * thick * normal
    boxes = [Box(center=tuple(center), half_size=(half_len, w, 0.5 * thick), pitch=-angle)]
    plateau = (x1, gx1) if angle > 0 else (gx0, x0)
    boxes.append(
        Box(
            center=(0.5 * (plateau[0] + plateau[1]), 0.0, 0.5 * (rise - d)),
            half_size=(0.5 * (plateau[1] - plateau[0]), w, 0.5 * (rise + d)),
        )
    )

    def profile(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        s = np.minimum(np.maximum(x - x0, 0.0), common.length) * math.tan(angle)
        return _broadcast(z0 + s, x, y)

    return {"boxes": tuple(boxes), "profile": profile}


def _build_stairs(common: _Common, cfg: TerrainInstanceConfig, seed: int | None) -> dict[str, Any]:
    rise, tread = float(cfg.step_height), float(cfg.tread)
    n = int(common.length // tread) if abs(rise) > 0 else 0
    gx0, gx1 = common.ground_extent[:2]
    k = np.arange(1, n + 1)
    if rise > 0:  # level k on [x0 + (k-1) tread, x0 + k tread); the top level continues to the ground end
        edges = np.concatenate([[gx0], common.x0 + (k - 1) * tread, [gx1]])
        levels = np.concatenate([[0.0], k * rise])
    else:  # plateau n|rise| before x0, then levels (n-k)|rise|
        edges = np.concatenate([[gx0], common.x0 + (k - 1) * tread, [gx1]])
        levels = np.concatenate([[n * -rise], (n - k) * -rise])
    boxes, profile = _piecewise_x(common, edges, levels)
    return {"boxes": boxes, "profile": profile}


def _build_blocks(common: _Common, cfg: TerrainInstanceConfig, seed: int | None) -> dict[str, Any]:
    size, hw = float(cfg.block_size), float(cfg.half_width)
    nx, ny = round(common.length / size), round(2 * hw / size)
    rng = np.random.default_rng(seed)
    tops = rng.uniform(float(cfg.height_min), float(cfg.height_max), size=(nx, ny))
    d = common.box_depth
    boxes = tuple(
        Box(
            center=(common.x0 + (i + 0.5) * size, -hw + (j + 0.5) * size, 0.5 * (tops[i, j] - d)),
            half_size=(0.5 * size, 0.5 * size, 0.5 * (tops[i, j] + d)),
        )
        for i in range(nx)
        for j in range(ny)
    )

    def profile(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        i = np.floor((x - common.x0) / size).astype(np.intp)
        j = np.floor((y + hw) / size).astype(np.intp)
        on = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        return np.where(
            on, tops[np.minimum(np.maximum(i, 0), nx - 1), np.minimum(np.maximum(j, 0), ny - 1)], 0.0
        )

    return {"boxes": boxes, "profile": profile}


def _build_heightfield(common: _Common, cfg: TerrainInstanceConfig, seed: int | None) -> dict[str, Any]:
    res, hw = float(cfg.resolution), float(cfg.half_width)
    x_min, x_max = float(cfg.x_min), float(cfg.x_max)
    ncol = round((x_max - x_min) / res) + 1
    nrow = round(2 * hw / res) + 1
    xs = np.linspace(x_min, x_max, ncol)
    rng = np.random.default_rng(seed)
    h = rng.uniform(float(cfg.height_min), float(cfg.height_max), size=(nrow, ncol))
    feature = (xs >= common.x0) & (xs <= common.x0 + common.length)
    h[:, ~feature] = 0.0
    top = float(h.max())
    if top <= 0.0:
        raise ConfigError("terrains.yaml: heightfield has no positive height")
    data = (h / top).astype(np.float32)
    data.setflags(write=False)
    hf = HeightField(x_min, x_max, -hw, hw, top, data, float(cfg.base_thickness))
    return {"heightfield": hf, "domain": (x_min, x_max, -hw, hw), "floor_z": float(cfg.floor_z)}


TERRAIN_BUILDERS: dict[str, Callable[[_Common, TerrainInstanceConfig, int | None], dict[str, Any]]] = {
    "flat": _build_flat,
    "slope": _build_slope,
    "stairs": _build_stairs,
    "blocks": _build_blocks,
    "heightfield": _build_heightfield,
}
"""Terrain kind -> builder(common layout, instance config, seed) returning TerrainInstance fields."""


def terrain_names(config_name: str = "terrains") -> tuple[str, ...]:
    """Names of the configured instances, in config order."""
    return tuple(load(config_name).instances)


DIFFICULTY_KEYS = {
    "slope": "angle_deg",
    "stairs": "step_height",
    "blocks": "height_max",
    "heightfield": "height_max",
}
"""Per terrain kind, the instance parameter that ``difficulty`` scales (RL curriculum); flat has none."""


def make_terrain(
    name: str, seed: int | None = None, config_name: str = "terrains", difficulty: float = 1.0
) -> TerrainInstance:
    """Build terrain instance ``name`` from config; ``seed`` defaults to the instance's evaluation seed.

    ``difficulty`` (>= 0) multiplies the kind's severity parameter (:data:`DIFFICULTY_KEYS`: slope angle,
    stair rise, block or roughness height); 1.0 is the study's instance. Only training uses other values.
    """
    if not difficulty >= 0.0:
        raise ValueError(f"terrain difficulty must be >= 0, got {difficulty}")
    cfg = load(config_name)
    if name not in cfg.instances:
        raise ConfigError(f"{config_name}.yaml has no terrain instance '{name}' (have {list(cfg.instances)})")
    inst = cfg.instances[name]
    kind = inst.kind
    if difficulty != 1.0 and kind in DIFFICULTY_KEYS:
        key = DIFFICULTY_KEYS[kind]
        inst = replace(inst, **{key: float(getattr(inst, key)) * difficulty})
    if kind not in TERRAIN_BUILDERS:
        raise ConfigError(f"terrain '{name}': unknown kind '{kind}' (known: {sorted(TERRAIN_BUILDERS)})")
    g = cfg.ground
    extent = (float(g.x_min), float(g.x_max), -float(g.half_width), float(g.half_width))
    common = _Common(
        ground_extent=extent,
        box_depth=float(g.box_depth),
        spawn_xy=(float(cfg.spawn_xy[0]), float(cfg.spawn_xy[1])),
        x0=float(cfg.feature_start),
        length=float(cfg.feature_length),
    )
    if seed is None:
        seed = inst.seed
    fields: dict[str, Any] = {"domain": extent, "floor_z": 0.0}
    fields.update(TERRAIN_BUILDERS[kind](common, inst, seed))
    return TerrainInstance(
        name=name,
        kind=kind,
        seed=seed if inst.seed is not None else None,
        spawn_xy=common.spawn_xy,
        ground_extent=extent,
        **fields,
    )


def terrain_only_model(terrain: TerrainInstance) -> mujoco.MjModel:
    """A model holding only ``terrain``'s geoms (for ray casts and inspection)."""
    spec = mujoco.MjSpec()
    terrain.add_to_spec(spec)
    return spec.compile()
