"""Terrain instances: the height query agrees with MuJoCo's collision geometry; domains."""

import mujoco
import numpy as np
import pytest

from fly_g1_sim.robot import build_spec
from fly_g1_sim.terrain import make_terrain, terrain_names, terrain_only_model

NAMES = terrain_names()


def test_seven_instances() -> None:
    assert NAMES == ("flat", "rough", "uphill", "downhill", "upstairs", "downstairs", "discrete_steps")


@pytest.mark.parametrize("name", NAMES)
def test_height_query_matches_mj_ray(name: str) -> None:
    terrain = make_terrain(name)
    model = terrain_only_model(terrain)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    x0, x1, y0, y1 = terrain.domain
    rng = np.random.default_rng(3)
    xs = rng.uniform(max(x0, -4.0), min(x1, 20.0), 200)
    ys = rng.uniform(max(y0, -5.0), min(y1, 5.0), 200)
    expected = terrain.ground_height(xs, ys)
    geomid = np.zeros(1, np.int32)
    top = 20.0
    for x, y, h in zip(xs, ys, expected, strict=True):
        dist = mujoco.mj_ray(model, data, np.array([x, y, top]), np.array([0, 0, -1.0]), None, 1, -1, geomid)
        assert top - dist == pytest.approx(h, abs=1e-3), (x, y)


@pytest.mark.parametrize("name", NAMES)
def test_nan_outside_domain_and_flat_spawn(name: str) -> None:
    terrain = make_terrain(name)
    x0, x1, y0, y1 = terrain.domain
    h = terrain.ground_height(
        np.array([x0 - 0.01, x1 + 0.01, 0.0, 0.0]), np.array([0.0, 0.0, y0 - 0.01, y1 + 0.01])
    )
    assert np.all(np.isnan(h))
    sx, sy = terrain.spawn_xy
    near = terrain.ground_height(sx + np.linspace(-0.5, 0.5, 11), np.full(11, sy))
    assert np.ptp(near) == 0.0


def test_rough_domain_is_heightfield_extent() -> None:
    rough = make_terrain("rough")
    assert rough.domain[2:] == (-3.0, 3.0)
    assert np.isnan(rough.ground_height(5.0, -3.01))
    h = rough.ground_height(np.linspace(1, 17, 500), np.zeros(500))
    assert h.min() >= 0.0 and h.max() <= 0.06
    assert np.isfinite(make_terrain("discrete_steps").ground_height(5.0, -3.17))


def test_generation_is_a_pure_function_of_seed() -> None:
    a, b, c = (
        make_terrain("discrete_steps"),
        make_terrain("discrete_steps"),
        make_terrain("discrete_steps", 99),
    )
    assert a.boxes == b.boxes and a.boxes != c.boxes
    ra, rc = make_terrain("rough"), make_terrain("rough", seed=5)
    assert not np.array_equal(ra.heightfield.data, rc.heightfield.data)


def test_feature_extents() -> None:
    up, down = make_terrain("upstairs"), make_terrain("downstairs")
    assert up.ground_height(0.9, 0.0) == 0.0 and up.ground_height(1.05, 0.0) == pytest.approx(0.1)
    assert down.ground_height(1.05, 0.0) == pytest.approx(down.ground_height(0.0, 0.0) - 0.1)
    assert up.ground_height(25.0, 0.0) == pytest.approx(5.3)
    hill = make_terrain("uphill")
    assert hill.ground_height(9.0, 0.0) == pytest.approx(8.0 * np.tan(np.radians(10.0)))


def test_terrain_geoms_named_per_instance() -> None:
    model = build_spec(make_terrain("rough")).compile()
    assert model.geom("rough_hfield").id >= 0 and model.geom("rough_floor").id >= 0
