"""R1's foot terms: contacts, stumbles and clearance read from MuJoCo, and the two reward terms on them."""

from __future__ import annotations

from types import SimpleNamespace

import mujoco
import numpy as np

from fly_g1_policy.rl.feet import Feet
from fly_g1_policy.rl.rewards import feet_stumble, riser_clearance
from fly_g1_sim.terrain import make_terrain
from test_support.step_quantities import quantities

RADIUS = 0.02  # m, capsule radius of the test feet
# The first riser of the upstairs instance is the face x = 1.0 m (tread 0.1 m high up to x = 1.3 m).
SCENE = f"""
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <geom name="tread" type="box" pos="1.15 0 0.05" size="0.15 1 0.05"/>
    <body pos="0.5 0.3 {RADIUS - 0.001}"><freejoint/>
      <geom name="left_foot_1" type="capsule" size="{RADIUS} 0.05" euler="0 90 0"/></body>
    <body pos="{0.95 - RADIUS + 0.001} -0.3 0.06"><freejoint/>
      <geom name="right_foot_1" type="capsule" size="{RADIUS} 0.05" euler="0 90 0"/></body>
  </worldbody>
</mujoco>
"""


def _scene() -> tuple[Feet, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geoms = [model.geom("left_foot_1").id, model.geom("right_foot_1").id]
    return Feet(model, SimpleNamespace(foot_geoms=np.array(geoms), foot_side=np.array([0, 1]))), data


def test_a_toe_against_the_riser_is_a_stumble_and_a_tread_contact_is_not() -> None:
    feet, data = _scene()
    fs = feet.read(data, make_terrain("upstairs"), yaw=0.0, lookahead=0.1, max_normal_z=0.5)
    assert fs.contact.tolist() == [True, True]
    assert fs.stumble.tolist() == [False, True]


def test_clearance_is_over_the_highest_ground_under_or_ahead_of_the_foot() -> None:
    feet, data = _scene()
    fs = feet.read(data, make_terrain("upstairs"), yaw=0.0, lookahead=0.1, max_normal_z=0.5)
    # left: on the floor, 0.5 m from the riser; right: lowest point 6 cm - r up, 1 cm before the riser
    np.testing.assert_allclose(fs.rise, [0.0, 0.1], atol=1e-9)
    np.testing.assert_allclose(fs.clearance, [-0.001, 0.06 - RADIUS - 0.1], atol=1e-6)
    # facing backwards (yaw = pi) the riser is behind the right foot: nothing to clear
    back = feet.read(data, make_terrain("upstairs"), yaw=np.pi, lookahead=0.1, max_normal_z=0.5)
    np.testing.assert_allclose(back.rise, [0.0, 0.0], atol=1e-9)


def test_feet_stumble_counts_the_stumbling_sides() -> None:
    assert feet_stumble(quantities(foot_stumble=np.array([False, False]))) == 0.0
    assert feet_stumble(quantities(foot_stumble=np.array([True, True]))) == 2.0


RISER = {"rise_min": 0.02, "margin": 0.03}
"""m: the riser_clearance parameters of config/rl_smoke.yaml."""


def test_riser_clearance_charges_only_swing_feet_before_a_riser() -> None:
    low = np.array([-0.04, -0.04])  # both feet 4 cm below the riser top -> 7 cm short of a 3 cm margin
    swing = np.array([False, False])

    def shortfall(contact: np.ndarray, clearance: np.ndarray, rise: np.ndarray) -> float:
        return riser_clearance(
            quantities(foot_contact=contact, foot_clearance=clearance, foot_rise=rise), **RISER
        )

    both = shortfall(swing, low, np.array([0.1, 0.1]))
    assert np.isclose(both, 0.14), both
    level = shortfall(swing, low, np.zeros(2))
    stance = shortfall(np.array([True, False]), low, np.array([0.1, 0.0]))
    high = shortfall(swing, np.array([0.05, 0.05]), np.array([0.1, 0.1]))
    assert level == 0.0 and stance == 0.0 and high == 0.0


def test_the_training_env_lets_evicted_terrain_models_go() -> None:
    """With the foot terms on, an env keeps no reference to a model its caches dropped (a per-model reader
    cache once did, and each rollout worker grew to 12 GB)."""
    import sys

    from fly_g1_policy.rl.env import TerrainEnv
    from fly_g1_sim.typed_config import load

    cfg = load("rl_smoke")
    assert cfg.rewards["feet_stumble"].weight and cfg.physics.max_cached_models == 4
    env = TerrainEnv(cfg, np.random.default_rng(0))
    levels = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2]
    env.reset(["upstairs"], np.ones(1), {"upstairs": 0}, levels)
    env.step(np.zeros(29))
    first = env.sim.model
    held = sys.getrefcount(first)
    for level in range(1, 6):  # five other stair models: the first leaves both caches
        env.reset(["upstairs"], np.ones(1), {"upstairs": level}, levels)
        env.step(np.zeros(29))
    assert sys.getrefcount(first) < held, "the dropped model is still referenced"
    assert sys.getrefcount(first) == 2  # this test's name and getrefcount's argument
