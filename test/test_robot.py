"""The deployment contract applied to the compiled model."""

import itertools

import mujoco
import numpy as np
import pytest

from fly_g1_sim import joints
from fly_g1_sim.interface import servo_torque
from fly_g1_sim.robot import (
    apply_contract,
    apply_terrain_contact,
    build_model,
    load_robot_spec,
    robot_params,
    spawn,
    strip_visual_meshes,
    subtree_mass,
)
from fly_g1_sim.terrain import make_terrain

KP_METADATA = [40.179238471, 99.098427777, 40.179238471, 99.098427777, 28.501246196, 28.501246196,
               40.179238471, 99.098427777, 40.179238471, 99.098427777, 28.501246196, 28.501246196,
               40.179238471, 28.501246196, 28.501246196] + [14.250623098] * 5 + [16.778327481] * 2 + [
               14.250623098] * 5 + [16.778327481] * 2  # fmt: skip


def _raw_model() -> mujoco.MjModel:
    """The unmodified MJCF, compiled with the geom named ``floor`` that its contact pairs need."""
    spec = load_robot_spec()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.0, 1.0, 0.1])
    return spec.compile()


@pytest.fixture(scope="module")
def flat_model() -> tuple[mujoco.MjModel, mujoco.MjData]:
    return build_model(make_terrain("flat"), visual=True)


def test_mass_is_holosoma_plus_one_kg(flat_model) -> None:
    model, _ = flat_model
    raw = _raw_model()
    assert subtree_mass(raw) == pytest.approx(33.343, abs=5e-4)
    assert subtree_mass(model) == pytest.approx(34.343, abs=5e-4)


def test_integrator_and_timestep(flat_model) -> None:
    model, _ = flat_model
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == 0.001
    assert robot_params().substeps == 20


def test_solref_on_every_geom_and_no_pairs(flat_model) -> None:
    model, _ = flat_model
    np.testing.assert_array_equal(model.geom_solref, np.tile([0.005, 1.0], (model.ngeom, 1)))
    assert model.npair == 0


def test_solimp_left_unchanged(flat_model) -> None:
    model, _ = flat_model
    raw = _raw_model()
    np.testing.assert_array_equal(model.geom_solimp[: raw.ngeom], raw.geom_solimp)


def test_self_collisions_filtered(flat_model) -> None:
    model, _ = flat_model
    floor = model.geom("flat_floor").id
    robot = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and model.geom_contype[g]]
    assert len(robot) > 20

    def collides(a: int, b: int) -> bool:
        return bool(
            (model.geom_contype[a] & model.geom_conaffinity[b])
            or (model.geom_contype[b] & model.geom_conaffinity[a])
        )

    assert not any(collides(a, b) for a, b in itertools.combinations(robot, 2))
    assert all(collides(g, floor) for g in robot)
    assert model.geom_friction[floor, 0] == 0.8 and model.geom_priority[floor] == 1


def test_tau_max_matches_mjcf_actuatorfrcrange() -> None:
    raw = _raw_model()
    frc = np.array([raw.jnt_actfrcrange[raw.joint(n).id, 1] for n in joints.SDK_JOINT_NAMES])
    np.testing.assert_array_equal(robot_params().tau_max, frc)


def test_gains_are_reference_metadata() -> None:
    np.testing.assert_array_equal(robot_params().kp, KP_METADATA)


def test_servo_law_matches_actuator_force(flat_model) -> None:
    model, data = flat_model
    prm = robot_params()
    spawn(model, data, make_terrain("flat"))
    rng = np.random.default_rng(0)
    target = prm.default_pose + rng.uniform(-1.5, 1.5, 29)  # large errors exercise the force limit
    data.ctrl[:] = target
    data.qvel[6:] = rng.uniform(-3, 3, 29)
    mujoco.mj_forward(model, data)
    q = np.array([data.joint(n).qpos[0] for n in joints.SDK_JOINT_NAMES])
    qd = np.array([data.joint(n).qvel[0] for n in joints.SDK_JOINT_NAMES])
    expected = servo_torque(target, q, qd, prm.kp, prm.kd, prm.tau_max)
    np.testing.assert_allclose(data.actuator_force, expected, rtol=0, atol=1e-9)
    assert np.any(np.abs(expected) == prm.tau_max)


def test_spawn_puts_feet_just_above_ground(flat_model) -> None:
    model, data = flat_model
    spawn(model, data, make_terrain("flat"), yaw=0.05)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    for _ in range(50):
        mujoco.mj_step(model, data)
    assert data.ncon > 0
    w, _, _, z = data.qpos[3:7]
    assert 2 * np.arctan2(z, w) == pytest.approx(0.05, abs=1e-3)


def _walk(model: mujoco.MjModel, terrain, calls: int = 150) -> np.ndarray:
    """(calls, nq + nv + nsensordata) states under fixed swinging targets from the spawn pose."""
    data = mujoco.MjData(model)
    spawn(model, data, terrain, yaw=0.03)
    q0 = robot_params().default_pose
    out = []
    for k in range(calls):
        data.ctrl[:] = q0 + 0.3 * np.sin(0.1 * k + np.arange(29))
        mujoco.mj_step(model, data, nstep=20)
        out.append(np.concatenate([data.qpos, data.qvel, data.sensordata]))
    return np.array(out)


@pytest.mark.parametrize("name", ["flat", "rough", "upstairs", "discrete_steps"])
def test_physics_model_steps_bit_identically_to_full_model(name: str) -> None:
    terrain = make_terrain(name)
    full, _ = build_model(terrain, visual=True)
    physics, _ = build_model(terrain)
    assert physics.nmesh < full.nmesh and physics.ngeom < full.ngeom
    np.testing.assert_array_equal(physics.body_mass, full.body_mass)
    np.testing.assert_array_equal(physics.body_inertia, full.body_inertia)
    np.testing.assert_array_equal(_walk(physics, terrain), _walk(full, terrain))


def _array_fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {k: getattr(model, k) for k in dir(model) if isinstance(getattr(model, k, None), np.ndarray)}


@pytest.mark.parametrize("visual", [False, True])
def test_cached_contract_spec_compiles_to_the_same_model(visual: bool) -> None:
    terrain = make_terrain("upstairs", difficulty=0.6)
    build_model(make_terrain("flat"), visual=visual)  # the contract spec is now cached
    spec = load_robot_spec()
    apply_contract(spec, robot_params())
    if not visual:
        strip_visual_meshes(spec)
    apply_terrain_contact(terrain.add_to_spec(spec), robot_params())
    direct, cached = _array_fields(spec.compile()), _array_fields(build_model(terrain, visual=visual)[0])
    assert direct.keys() == cached.keys()
    for k in direct:
        np.testing.assert_array_equal(cached[k], direct[k], err_msg=k)
