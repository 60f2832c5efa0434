"""The study observation p (eqs. S-obs-raw, S-obs-scale)."""

import json

import mujoco
import numpy as np
import pytest

from fly_g1_sim import joints
from fly_g1_sim.interface import (
    build_observation,
    layout_metadata,
    observation_layout,
    projected_gravity,
    read_sensors,
)
from fly_g1_sim.robot import ModelIndex, build_model, robot_params, spawn
from fly_g1_sim.terrain import make_terrain

UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])


def _obs(**kw) -> np.ndarray:
    args = dict(
        quat_wxyz=UPRIGHT,
        gyro_body=np.zeros(3),
        command3=np.zeros(3),
        q_sdk29=robot_params().default_pose,
        qd_sdk29=np.zeros(29),
        prev_action15=np.zeros(15),
    )
    args.update(kw)
    return build_observation(**args)


def test_layout_blocks_and_scales() -> None:
    terms = observation_layout()
    assert [t.name for t in terms] == [
        "projected_gravity", "base_ang_vel", "command", "joint_pos_rel", "joint_vel", "prev_action",
    ]  # fmt: skip
    assert [t.stop - t.start for t in terms] == [3, 3, 3, 29, 29, 15]
    assert terms[-1].stop == 82
    assert [t.scale for t in terms] == [1.0, 0.2, 1.0, 1.0, 0.05, 1.0]
    meta = layout_metadata()
    assert all(isinstance(v, str) for v in meta.values())
    assert len(json.loads(meta["observation_layout"])) == 6


def test_default_pose_upright_gives_gravity_only() -> None:
    p = _obs()
    assert p.shape == (82,) and p.dtype == np.float64
    expected = np.zeros(82)
    expected[2] = -1.0
    np.testing.assert_array_equal(p, expected)


def test_projected_gravity_of_pitch() -> None:
    th = 0.3  # nose down pitch about +y: gravity leans toward body +x... check sign via rotation matrix
    quat = np.array([np.cos(th / 2), 0.0, np.sin(th / 2), 0.0])
    R = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    np.testing.assert_allclose(projected_gravity(quat), R.T @ [0, 0, -1], atol=1e-15)


def test_scales_and_isaac_order() -> None:
    q = robot_params().default_pose.copy()
    qd = np.zeros(29)
    sdk = joints.SDK_JOINT_NAMES.index("left_elbow_joint")
    isaac = joints.ISAAC_JOINT_NAMES.index("left_elbow_joint")
    q[sdk] += 0.5
    qd[sdk] = 2.0
    p = _obs(q_sdk29=q, qd_sdk29=qd, gyro_body=np.array([1.0, -2.0, 3.0]), command3=np.array([0.5, 0, 0.1]))
    np.testing.assert_allclose(p[3:6], [0.2, -0.4, 0.6])
    np.testing.assert_array_equal(p[6:9], [0.5, 0, 0.1])
    assert p[9 + isaac] == pytest.approx(0.5) and np.count_nonzero(p[9:38]) == 1
    assert p[38 + isaac] == pytest.approx(0.1) and np.count_nonzero(p[38:67]) == 1


def test_clip_before_scaling_and_raw_previous_action() -> None:
    a = np.zeros(15)
    a[0], a[1] = 150.0, 25.0  # previous raw action is unclipped by the +-20 action clip
    p = _obs(gyro_body=np.array([600.0, 0, 0]), qd_sdk29=np.full(29, -1000.0), prev_action15=a)
    assert p[3] == pytest.approx(100.0 * 0.2)
    np.testing.assert_allclose(p[38:67], -100.0 * 0.05)
    assert p[67] == 100.0 and p[68] == 25.0


def test_read_sensors_from_model() -> None:
    terrain = make_terrain("flat")
    model, data = build_model(terrain)
    spawn(model, data, terrain, yaw=0.3)
    s = read_sensors(model, data)
    np.testing.assert_allclose(s.quat_wxyz, data.qpos[3:7], atol=1e-12)
    np.testing.assert_allclose(s.q_sdk, robot_params().default_pose)
    assert s.gyro_body.shape == (3,) and s.qd_sdk.shape == (29,)


def test_imu_reading_is_of_the_same_state_as_the_joints() -> None:
    """Quat and gyro equal the MJCF's IMU sensors once they are evaluated at x_t (mj_forward)."""
    terrain = make_terrain("flat")
    model, data = build_model(terrain)
    spawn(model, data, terrain, yaw=0.3)
    data.ctrl[:] = robot_params().default_pose + 0.3
    mujoco.mj_step(model, data, nstep=37)
    s = read_sensors(model, data)
    ix = ModelIndex.from_model(model)
    lagged = data.sensordata[ix.gyro_adr : ix.gyro_adr + 3].copy()
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(s.quat_wxyz, data.sensordata[ix.quat_adr : ix.quat_adr + 4], atol=1e-12)
    np.testing.assert_allclose(s.gyro_body, data.sensordata[ix.gyro_adr : ix.gyro_adr + 3], atol=1e-12)
    assert not np.allclose(s.gyro_body, lagged, atol=1e-6)  # the sensor itself lags one substep
