"""The observation map O and the action map A of the study (supplement S1), over plain arrays.

Inputs are exactly what a ROS node receives (``sensor_msgs/Imu`` orientation and angular velocity,
``sensor_msgs/JointState`` position and velocity in SDK order), so the ROS policy node, training and the
headless runner call the same functions.

Observation (eqs. S-obs-raw, S-obs-scale), 82 entries::

    r = [g^B (3), omega^B (3), c (3), q^I - q0^I (29), qdot^I (29), a_{t-1} (15)]
    p = clip(r, -100, 100) * D,  D = diag(1_3, 0.2 1_3, 1_3, 1_29, 0.05 1_29, 1_15)

Action (eqs. S-target15, S-target29, S-permutation)::

    v = o + 0.25 clip(a, -20, 20)                     (15, policy order)
    q*^I = q_hold^I (I - E E^T) + v E^T                (29, Isaac order)
    q*^S = q*^I Pi^T                                   (29, SDK order)

Servo (eq. S-servo): ``tau = clip(kp (q* - q) - kd qdot, -tau_max, tau_max)``.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass

import mujoco
import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.robot import ModelIndex, RobotParams, robot_params

OBSERVATION_DIM = 82


@dataclass(frozen=True)
class ObservationTerm:
    """One block of the observation vector ``p``: ``p[start:stop]`` = clip(raw) * ``scale``."""

    name: str
    start: int
    stop: int
    scale: float
    order: str
    """Joint order of the block ("isaac", "policy") or "" for non-joint terms."""
    unit: str

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)


@functools.lru_cache(maxsize=2)
def observation_layout(config_name: str = "robot") -> tuple[ObservationTerm, ...]:
    """The six observation blocks in order, with slices and scales from ``config/robot.yaml``."""
    prm = robot_params(config_name)
    spec = [
        ("projected_gravity", 3, 1.0, "", "1 (unit vector, body frame)"),
        ("base_ang_vel", 3, prm.ang_vel_scale, "", "rad/s (body frame)"),
        ("command", 3, 1.0, "", "m/s, m/s, rad/s (vx, vy, yaw rate)"),
        ("joint_pos_rel", joints.NUM_JOINTS, 1.0, "isaac", "rad"),
        ("joint_vel", joints.NUM_JOINTS, prm.joint_vel_scale, "isaac", "rad/s"),
        ("prev_action", joints.NUM_POLICY_JOINTS, 1.0, "policy", "raw action"),
    ]
    terms, start = [], 0
    for name, n, scale, order, unit in spec:
        terms.append(ObservationTerm(name, start, start + n, scale, order, unit))
        start += n
    assert start == OBSERVATION_DIM
    return tuple(terms)


@functools.lru_cache(maxsize=2)
def observation_scale(config_name: str = "robot") -> np.ndarray:
    """(82,) diagonal of D."""
    d = np.empty(OBSERVATION_DIM)
    for term in observation_layout(config_name):
        d[term.slice] = term.scale
    d.setflags(write=False)
    return d


def layout_metadata(config_name: str = "robot") -> dict[str, str]:
    """The observation/action interface as string key/values suitable for ONNX ``metadata_props``."""
    prm = robot_params(config_name)
    return {
        "observation_dim": str(OBSERVATION_DIM),
        "observation_layout": json.dumps(
            [
                {"name": t.name, "start": t.start, "stop": t.stop, "scale": t.scale, "order": t.order}
                for t in observation_layout(config_name)
            ]
        ),
        "observation_clip": repr(prm.observation_clip),
        "isaac_joint_names": json.dumps(joints.ISAAC_JOINT_NAMES),
        "sdk_joint_names": json.dumps(joints.SDK_JOINT_NAMES),
        "action_joint_names": json.dumps(joints.POLICY_JOINT_NAMES),
        "action_clip": repr(prm.action_clip),
        "action_scale": repr(prm.action_scale),
        "default_joint_pos_isaac": json.dumps(prm.default_pose[joints.ISAAC_FROM_SDK].tolist()),
        "action_offsets": json.dumps(prm.offsets.tolist()),
    }


def projected_gravity(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 3) unit gravity direction in the body frame, g^B = R^T (0, 0, -1), from (..., 4) (w, x, y, z)
    quaternions rotating body to world."""
    q = np.asarray(quat_wxyz)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty((*q.shape[:-1], 3))
    out[..., 0] = 2.0 * (w * y - x * z)
    out[..., 1] = -2.0 * (y * z + w * x)
    out[..., 2] = -(w * w - x * x - y * y + z * z)
    return out


@functools.lru_cache(maxsize=2)
def _interface_constants(config_name: str) -> tuple[RobotParams, np.ndarray, np.ndarray]:
    prm = robot_params(config_name)
    q0_isaac = prm.default_pose[joints.ISAAC_FROM_SDK].copy()
    q0_isaac.setflags(write=False)
    return prm, q0_isaac, observation_scale(config_name)


def build_observation(
    quat_wxyz: np.ndarray,
    gyro_body: np.ndarray,
    command3: np.ndarray,
    q_sdk29: np.ndarray,
    qd_sdk29: np.ndarray,
    prev_action15: np.ndarray,
    config_name: str = "robot",
) -> np.ndarray:
    """Study observation ``p`` (82,) float64 (eqs. S-obs-raw, S-obs-scale).

    Args:
        quat_wxyz: (4,) base orientation (w, x, y, z), body -> world (Imu.orientation).
        gyro_body: (3,) body-frame angular velocity, rad/s (Imu.angular_velocity).
        command3: (3,) command (vx m/s, vy m/s, yaw rate rad/s).
        q_sdk29: (29,) joint positions, rad, SDK order (JointState.position).
        qd_sdk29: (29,) joint velocities, rad/s, SDK order (JointState.velocity).
        prev_action15: (15,) previous raw (unclipped) policy action; zeros at the first call.
    """
    prm, q0_isaac, scale = _interface_constants(config_name)
    q = np.asarray(q_sdk29, dtype=np.float64)
    qd = np.asarray(qd_sdk29, dtype=np.float64)
    r = np.empty(OBSERVATION_DIM)
    r[0:3] = projected_gravity(np.asarray(quat_wxyz, dtype=np.float64))
    r[3:6] = gyro_body
    r[6:9] = command3
    r[9:38] = q[joints.ISAAC_FROM_SDK] - q0_isaac
    r[38:67] = qd[joints.ISAAC_FROM_SDK]
    r[67:82] = prev_action15
    np.minimum(np.maximum(r, -prm.observation_clip, out=r), prm.observation_clip, out=r)  # clip
    r *= scale
    return r


@dataclass(frozen=True)
class SensorReading:
    """The sensor quantities the controller side sees (Imu + JointState), SDK order."""

    quat_wxyz: np.ndarray
    """(4,) base orientation (w, x, y, z), body -> world."""
    gyro_body: np.ndarray
    """(3,) body-frame angular velocity, rad/s."""
    q_sdk: np.ndarray
    """(29,) joint positions, rad."""
    qd_sdk: np.ndarray
    """(29,) joint velocities, rad/s."""


class SensorReader:
    """Reads :class:`SensorReading` of the state x_t in ``(model, data)``: what the MJCF's IMU (the
    ``base_quat`` framequat and ``base_gyro`` gyro at site ``imu_in_pelvis``) measures, computed from the
    free joint's qpos/qvel rotated into the site's frame, and the joint qpos/qvel. MuJoCo evaluates its
    sensors before the last substep's integration, 1 ms behind the joint state; the study defines p_t
    from x_t, so every entry here reads the same state. Addresses are resolved once."""

    def __init__(self, model: mujoco.MjModel, params: RobotParams | None = None) -> None:
        params = params or robot_params()
        self.index = ix = ModelIndex.from_model(model, params)
        site = model.site(params.imu_site)
        if model.body_jntadr[site.bodyid[0]] != model.joint(params.base_joint).id:
            raise ValueError(f"IMU site {params.imu_site} is not on the body of {params.base_joint}")
        for name in (params.quat_sensor, params.gyro_sensor):
            if model.sensor(name).objid[0] != site.id:
                raise ValueError(f"sensor {name} is not at the IMU site {params.imu_site}")
        self._quat = slice(ix.base_qpos + 3, ix.base_qpos + 7)
        self._gyro = slice(ix.base_qvel + 3, ix.base_qvel + 6)
        q_site = np.array(site.quat, dtype=np.float64)
        self._site_quat = None if np.array_equal(q_site, [1.0, 0.0, 0.0, 0.0]) else q_site
        """The site's orientation on the pelvis (None: the pelvis frame itself)."""

    def read(self, data: mujoco.MjData) -> SensorReading:
        """Copy the sensor quantities of the current state out of ``data``."""
        return self.read_state(data.qpos, data.qvel)

    def read_state(self, qpos: np.ndarray, qvel: np.ndarray) -> SensorReading:
        """The sensor quantities (copies, each field (..., k)) of states (..., nq) / (..., nv) of this
        reader's model: one ``data.qpos`` / ``data.qvel``, or those of many simulators of it stacked."""
        ix = self.index
        quat = qpos[..., self._quat].copy()
        gyro = qvel[..., self._gyro].copy()  # free joint: body-frame angular velocity
        if self._site_quat is not None:
            inverse = self._site_quat * np.array([1.0, -1.0, -1.0, -1.0])
            for k in np.ndindex(quat.shape[:-1]):  # mju_* act on one quaternion
                body_quat, body_gyro = quat[k].copy(), gyro[k].copy()
                mujoco.mju_mulQuat(quat[k], body_quat, self._site_quat)
                mujoco.mju_rotVecQuat(gyro[k], body_gyro, inverse)
        return SensorReading(
            quat_wxyz=quat, gyro_body=gyro, q_sdk=qpos[..., ix.joint_qpos], qd_sdk=qvel[..., ix.joint_qvel]
        )


def read_sensors(model: mujoco.MjModel, data: mujoco.MjData) -> SensorReading:
    """One-shot :meth:`SensorReader.read` (resolve addresses each call; use SensorReader in loops)."""
    return SensorReader(model).read(data)


# ------------------------------------------------------------------------------------------------ action


@functools.lru_cache(maxsize=2)
def _action_constants(config_name: str) -> tuple[RobotParams, np.ndarray]:
    prm = robot_params(config_name)
    hold = prm.hold_targets.copy()  # SDK order; entries of policy joints are overwritten every call
    hold.setflags(write=False)
    return prm, hold


def targets_from_action15(a_raw15: np.ndarray, config_name: str = "robot") -> np.ndarray:
    """Joint targets q*^S (29,) rad, SDK order, from the 15 raw policy actions (policy order).

    Index form of eqs. S-target15/29/permutation: policy joint k goes to SDK index POLICY_SDK_INDEX[k],
    the 14 arm joints keep their hold targets.
    """
    prm, hold = _action_constants(config_name)
    a = np.clip(np.asarray(a_raw15, dtype=np.float64), -prm.action_clip, prm.action_clip)
    q = hold.copy()
    q[joints.POLICY_SDK_INDEX] = prm.offsets + prm.action_scale * a
    return q


def targets_from_action15_matrix(a_raw15: np.ndarray, config_name: str = "robot") -> np.ndarray:
    """Literal matrix form of eqs. S-target15/29/permutation (reference for tests; same result)."""
    prm, hold = _action_constants(config_name)
    v = prm.offsets + prm.action_scale * np.clip(
        np.asarray(a_raw15, float), -prm.action_clip, prm.action_clip
    )
    hold_isaac = hold[joints.ISAAC_FROM_SDK]
    E, PI = joints.E, joints.PI
    q_isaac = hold_isaac @ (np.eye(joints.NUM_JOINTS) - E @ E.T) + v @ E.T
    return q_isaac @ PI.T


def targets_from_action29(
    a_raw29_sdk: np.ndarray, scale: float = 0.25, config_name: str = "robot"
) -> np.ndarray:
    """Joint targets (..., 29) rad, SDK order, for a 29-output controller (the reference walker) from raw
    actions (..., 29): ``q0 + scale * a`` with the 14 arm joints replaced by their hold targets. No
    clipping."""
    prm, hold = _action_constants(config_name)
    q = prm.default_pose + scale * np.asarray(a_raw29_sdk, dtype=np.float64)
    q[..., joints.HELD_SDK_INDEX] = hold[joints.HELD_SDK_INDEX]
    return q


def servo_torque(
    q_target: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    tau_max: np.ndarray,
) -> np.ndarray:
    """Eq. S-servo: ``clip(kp (q* - q) - kd qdot, -tau_max, tau_max)`` (N m), all (29,) SDK order."""
    return np.clip(kp * (q_target - q) - kd * qd, -tau_max, tau_max)


def interface_metadata(config_name: str = "robot") -> dict[str, object]:
    """The engineered observation-action interface as a JSON-serialisable dict (checkpoint metadata):
    observation layout and scales, action clip/scale/offsets, hold targets, servo gains and effort
    limits, both joint orders (SDK order for per-joint arrays unless the key says otherwise)."""
    prm = robot_params(config_name)
    meta: dict[str, object] = {
        k: json.loads(v) if k not in ("observation_clip", "action_clip", "action_scale") else float(v)
        for k, v in layout_metadata(config_name).items()
    }
    meta.update(
        {
            "hold_targets_sdk": prm.hold_targets.tolist(),
            "held_joint_names": list(joints.HELD_JOINT_NAMES_SDK),
            "kp_sdk": prm.kp.tolist(),
            "kd_sdk": prm.kd.tolist(),
            "tau_max_sdk": prm.tau_max.tolist(),
            "policy_hz": prm.policy_hz,
            "substeps": prm.substeps,
            "timestep": prm.timestep,
        }
    )
    return meta
