"""Joint orders of the G1 and the selection/permutation matrices of the study (supplement S1).

Two orders exist for the 29 actuated joints:

* **SDK order** (superscript S): the Unitree SDK / MJCF actuator order of holosoma's ``g1_29dof.xml``:
  left leg (6), right leg (6), waist yaw/roll/pitch, left arm (7), right arm (7). Everything that touches
  MuJoCo or ROS (``ctrl``, ``sensor_msgs/JointState``) uses this order.
* **Isaac order** (superscript I): IsaacLab's breadth-first traversal of the kinematic tree. The policy's
  observation terms ``q - q0`` and ``qdot`` and its 15 actions use this order.

The 15 policy-controlled joints (12 leg + 3 waist) appear in policy action order, which is their relative
order within the Isaac order.

Matrices (row-vector convention of the paper, eqs. S-target29 and S-permutation):

* ``E`` (29 x 15): ``E[i, k] = 1`` iff Isaac joint ``i`` is policy joint ``k``; ``E.T @ E = I_15``.
* ``PI`` (29 x 29): ``PI[s, i] = 1`` iff SDK joint ``s`` is Isaac joint ``i``; ``q^S = q^I PI^T``.

Index arrays give the same maps without matrix products:

* ``q_sdk = q_isaac[SDK_FROM_ISAAC]`` and ``q_isaac = q_sdk[ISAAC_FROM_SDK]``;
* ``POLICY_ISAAC_INDEX[k]`` / ``POLICY_SDK_INDEX[k]``: index of policy joint ``k`` in Isaac / SDK order.
"""

from __future__ import annotations

import numpy as np

NUM_JOINTS = 29
NUM_POLICY_JOINTS = 15

_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
_ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw")

SDK_JOINT_NAMES: tuple[str, ...] = (
    *(f"left_{j}_joint" for j in _LEG),
    *(f"right_{j}_joint" for j in _LEG),
    "waist_yaw_joint",
    "waist_roll_joint",
    "waist_pitch_joint",
    *(f"left_{j}_joint" for j in _ARM),
    *(f"right_{j}_joint" for j in _ARM),
)
"""The 29 joint names in SDK order (= MJCF actuator order)."""

ISAAC_JOINT_NAMES: tuple[str, ...] = (
    "left_hip_pitch_joint",
    "right_hip_pitch_joint",
    "waist_yaw_joint",
    "left_hip_roll_joint",
    "right_hip_roll_joint",
    "waist_roll_joint",
    "left_hip_yaw_joint",
    "right_hip_yaw_joint",
    "waist_pitch_joint",
    "left_knee_joint",
    "right_knee_joint",
    "left_shoulder_pitch_joint",
    "right_shoulder_pitch_joint",
    "left_ankle_pitch_joint",
    "right_ankle_pitch_joint",
    "left_shoulder_roll_joint",
    "right_shoulder_roll_joint",
    "left_ankle_roll_joint",
    "right_ankle_roll_joint",
    "left_shoulder_yaw_joint",
    "right_shoulder_yaw_joint",
    "left_elbow_joint",
    "right_elbow_joint",
    "left_wrist_roll_joint",
    "right_wrist_roll_joint",
    "left_wrist_pitch_joint",
    "right_wrist_pitch_joint",
    "left_wrist_yaw_joint",
    "right_wrist_yaw_joint",
)
"""The 29 joint names in Isaac (IsaacLab breadth-first) order."""


def _is_policy_joint(name: str) -> bool:
    """Leg and waist joints are policy-controlled; the 14 arm joints are held."""
    return not any(part in name for part in ("shoulder", "elbow", "wrist"))


POLICY_JOINT_NAMES: tuple[str, ...] = tuple(n for n in ISAAC_JOINT_NAMES if _is_policy_joint(n))
"""The 15 policy-controlled joints in policy action order (their Isaac order)."""

HELD_JOINT_NAMES_SDK: tuple[str, ...] = tuple(n for n in SDK_JOINT_NAMES if not _is_policy_joint(n))
"""The 14 held (arm) joints in SDK order."""

ISAAC_FROM_SDK: np.ndarray = np.array([SDK_JOINT_NAMES.index(n) for n in ISAAC_JOINT_NAMES], dtype=np.intp)
"""(29,) SDK index of each Isaac joint: ``q_isaac = q_sdk[ISAAC_FROM_SDK]``."""

SDK_FROM_ISAAC: np.ndarray = np.array([ISAAC_JOINT_NAMES.index(n) for n in SDK_JOINT_NAMES], dtype=np.intp)
"""(29,) Isaac index of each SDK joint: ``q_sdk = q_isaac[SDK_FROM_ISAAC]``."""

POLICY_ISAAC_INDEX: np.ndarray = np.array(
    [ISAAC_JOINT_NAMES.index(n) for n in POLICY_JOINT_NAMES], dtype=np.intp
)
"""(15,) Isaac index of each policy joint."""

POLICY_SDK_INDEX: np.ndarray = np.array([SDK_JOINT_NAMES.index(n) for n in POLICY_JOINT_NAMES], dtype=np.intp)
"""(15,) SDK index of each policy joint."""

HELD_SDK_INDEX: np.ndarray = np.array([SDK_JOINT_NAMES.index(n) for n in HELD_JOINT_NAMES_SDK], dtype=np.intp)
"""(14,) SDK indices of the held arm joints."""


def _selection_matrix() -> np.ndarray:
    E = np.zeros((NUM_JOINTS, NUM_POLICY_JOINTS))
    E[POLICY_ISAAC_INDEX, np.arange(NUM_POLICY_JOINTS)] = 1.0
    return E


def _permutation_matrix() -> np.ndarray:
    P = np.zeros((NUM_JOINTS, NUM_JOINTS))
    P[np.arange(NUM_JOINTS), SDK_FROM_ISAAC] = 1.0
    return P


E: np.ndarray = _selection_matrix()
"""(29, 15) selection of the policy-controlled joints, Isaac rows."""

PI: np.ndarray = _permutation_matrix()
"""(29, 29) Isaac -> SDK permutation: ``q_sdk = PI @ q_isaac`` (row form ``q^S = q^I PI^T``)."""

for _arr in (ISAAC_FROM_SDK, SDK_FROM_ISAAC, POLICY_ISAAC_INDEX, POLICY_SDK_INDEX, HELD_SDK_INDEX, E, PI):
    _arr.setflags(write=False)
del _arr
