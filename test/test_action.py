"""Action -> joint-target maps (eqs. S-target15/29/permutation)."""

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.interface import (
    targets_from_action15,
    targets_from_action15_matrix,
    targets_from_action29,
)
from fly_g1_sim.robot import robot_params


def test_zero_action_gives_default_pose() -> None:
    np.testing.assert_array_equal(targets_from_action15(np.zeros(15)), robot_params().default_pose)


def test_index_form_equals_matrix_form() -> None:
    a = np.random.default_rng(1).normal(0, 15, 15)
    np.testing.assert_allclose(targets_from_action15(a), targets_from_action15_matrix(a), atol=1e-15)


def test_clip_scale_offset_and_placement() -> None:
    prm = robot_params()
    a = np.zeros(15)
    k = joints.POLICY_JOINT_NAMES.index("right_knee_joint")
    a[k] = 50.0  # clipped to 20
    q = targets_from_action15(a)
    s = joints.SDK_JOINT_NAMES.index("right_knee_joint")
    assert q[s] == prm.default_pose[s] + 0.25 * 20.0
    others = np.delete(np.arange(29), s)
    np.testing.assert_array_equal(q[others], prm.default_pose[others])


def test_arms_hold_for_any_action() -> None:
    prm = robot_params()
    q = targets_from_action15(np.full(15, 7.0))
    np.testing.assert_array_equal(q[joints.HELD_SDK_INDEX], prm.hold_targets[joints.HELD_SDK_INDEX])


def test_action29_scales_legs_and_holds_arms() -> None:
    prm = robot_params()
    a = np.arange(29.0)
    q = targets_from_action29(a)
    np.testing.assert_allclose(q[:15], prm.default_pose[:15] + 0.25 * a[:15])
    np.testing.assert_array_equal(q[15:], prm.default_pose[15:])
