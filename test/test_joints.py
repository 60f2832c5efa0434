"""Joint orders, selection E and permutation Pi."""

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.robot import load_robot_spec


def test_selection_is_orthonormal() -> None:
    assert joints.E.shape == (29, 15)
    np.testing.assert_array_equal(joints.E.T @ joints.E, np.eye(15))


def test_permutation_is_a_permutation() -> None:
    P = joints.PI
    assert P.shape == (29, 29)
    np.testing.assert_array_equal(P.sum(axis=0), np.ones(29))
    np.testing.assert_array_equal(P.sum(axis=1), np.ones(29))
    np.testing.assert_array_equal(P @ P.T, np.eye(29))


def test_permutation_maps_isaac_names_to_sdk_names() -> None:
    isaac = np.array(joints.ISAAC_JOINT_NAMES)
    sdk = np.array(joints.SDK_JOINT_NAMES)
    assert list(isaac[joints.SDK_FROM_ISAAC]) == list(sdk)
    assert list(sdk[joints.ISAAC_FROM_SDK]) == list(isaac)
    idx = np.arange(29.0)
    np.testing.assert_array_equal(joints.PI @ idx, idx[joints.SDK_FROM_ISAAC])


def test_policy_joints_are_legs_and_waist_in_isaac_order() -> None:
    names = joints.POLICY_JOINT_NAMES
    assert len(names) == 15
    assert names[:3] == ("left_hip_pitch_joint", "right_hip_pitch_joint", "waist_yaw_joint")
    assert sorted(joints.POLICY_ISAAC_INDEX) == list(joints.POLICY_ISAAC_INDEX)
    assert set(names) == set(joints.SDK_JOINT_NAMES[:15])
    np.testing.assert_array_equal(joints.E[joints.POLICY_ISAAC_INDEX, np.arange(15)], np.ones(15))


def test_names_match_mjcf_actuators() -> None:
    spec = load_robot_spec()
    assert tuple(a.name for a in spec.actuators) == joints.SDK_JOINT_NAMES
    assert set(joints.ISAAC_JOINT_NAMES) == set(joints.SDK_JOINT_NAMES)
