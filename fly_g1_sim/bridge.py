"""Sensor quantities <-> ROS messages, both directions, in one place.

sim_node writes :class:`~fly_g1_sim.interface.SensorReading` into ``sensor_msgs/JointState`` +
``sensor_msgs/Imu``; policy_node reads them back. float64 fields carry the values unchanged, so the ROS
path feeds the observation builder bit-identical inputs to the headless runner's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.input_ranges import (
    InputRanges,
    MessageError,
    check_array,
    check_unit_quaternion,
    input_ranges,
)
from fly_g1_sim.interface import SensorReading

TOPIC_JOINT_STATES = "/joint_states"
TOPIC_IMU = "/imu"
TOPIC_CMD_VEL = "/cmd_vel"
TOPIC_TARGETS = "/fly_g1/joint_targets"
TOPIC_CORE_STATE = "/fly_g1/core_state"
TOPIC_EVENTS = "/fly_g1/events"
TOPIC_ODOM = "/fly_g1/odom"
TOPIC_INTERVENTION = "/fly_g1/intervention/state"


_RECORDED_TYPES = {
    "EpisodeEvent": ("fly_g1_msgs.msg", "EpisodeEvent"),
    "JointTargets": ("fly_g1_msgs.msg", "JointTargets"),
    "CoreState": ("fly_g1_msgs.msg", "CoreState"),
    "JointState": ("sensor_msgs.msg", "JointState"),
    "Odometry": ("nav_msgs.msg", "Odometry"),
}


class MessageDecoder:
    """CDR bytes of a recorded message -> the ROS message, for the types the study reads back from bags
    (:data:`_RECORDED_TYPES`, by their message name).

    Raises ImportError (naming ``source env.sh``) if the ROS message packages are not importable."""

    def __init__(self) -> None:
        import importlib

        try:
            from rclpy.serialization import deserialize_message

            self._classes = {
                name: getattr(importlib.import_module(module), cls)
                for name, (module, cls) in _RECORDED_TYPES.items()
            }
        except ImportError as exc:
            raise ImportError(f"reading bags needs the ROS environment (source env.sh): {exc}") from exc
        self._deserialize = deserialize_message

    def __call__(self, type_name: str, data: bytes) -> Any:
        """The message of type ``type_name`` (e.g. ``JointState``) serialized in ``data``."""
        return self._deserialize(data, self._classes[type_name])


def serialize(msg: Any) -> bytes:
    """A ROS message's CDR bytes (what a publisher sends and a bag stores)."""
    from rclpy.serialization import serialize_message

    return bytes(serialize_message(msg))


def stamp_to_sec(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def stamp_parts(t: float) -> tuple[int, int]:
    """(sec, nanosec) of the builtin_interfaces/Time for time ``t`` [s] (rounded to the nanosecond)."""
    ns = round(t * 1e9)
    return divmod(ns, 1_000_000_000)


def sec_to_stamp(t: float, stamp) -> None:
    """Write time ``t`` [s] into a builtin_interfaces/Time (rounded to the nanosecond)."""
    stamp.sec, stamp.nanosec = stamp_parts(t)


def episode_event(
    msg_type, kind: int, reason: str, terrain: str, speed: float, yaw_offset: float, seed: int, step: int,
    time: float,
):  # fmt: skip
    """A ``fly_g1_msgs/EpisodeEvent`` (``msg_type``) of the episode's condition, at policy call ``step``
    and sim time ``time`` [s], stamped with that time (what sim_node and intervention_node publish)."""
    ev = msg_type(
        kind=int(kind), reason=reason, terrain=terrain, speed=float(speed), yaw_offset=float(yaw_offset),
        seed=int(seed), step=int(step), time=float(time),
    )  # fmt: skip
    sec_to_stamp(time, ev.header.stamp)
    return ev


def fill_joint_state(msg, reading: SensorReading, effort: np.ndarray) -> None:
    """JointState in SDK order: position [rad], velocity [rad/s], effort [N m]."""
    msg.name = list(joints.SDK_JOINT_NAMES)
    msg.position = reading.q_sdk.tolist()
    msg.velocity = reading.qd_sdk.tolist()
    msg.effort = np.asarray(effort, dtype=np.float64).tolist()


def fill_imu(msg, reading: SensorReading, accel: np.ndarray, frame_id: str) -> None:
    """Imu: orientation (x, y, z, w) body->world, body angular velocity, specific force [m/s^2]."""
    w, x, y, z = reading.quat_wxyz
    msg.header.frame_id = frame_id
    msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z = (
        float(w),
        float(x),
        float(y),
        float(z),
    )
    g = reading.gyro_body
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (
        float(g[0]),
        float(g[1]),
        float(g[2]),
    )
    a = accel
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (
        float(a[0]),
        float(a[1]),
        float(a[2]),
    )


_SDK_INDEX = {name: i for i, name in enumerate(joints.SDK_JOINT_NAMES)}


def joint_arrays(
    names, position, velocity, ranges: InputRanges | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(q [rad], qd [rad/s]) in SDK order from JointState fields (any name order); MessageError if the set
    of names is wrong or a value is NaN/inf or outside ``ranges`` (default: config/robot.yaml)."""
    if len(names) != joints.NUM_JOINTS or len(position) != len(names) or len(velocity) != len(names):
        raise MessageError(
            f"joint state needs {joints.NUM_JOINTS} names/positions/velocities, got "
            f"{len(names)}/{len(position)}/{len(velocity)}"
        )
    q = np.empty(joints.NUM_JOINTS)
    qd = np.empty(joints.NUM_JOINTS)
    seen = set()
    for name, p, v in zip(names, position, velocity, strict=True):
        i = _SDK_INDEX.get(name)
        if i is None or i in seen:
            raise MessageError(f"unknown or repeated joint name '{name}'")
        seen.add(i)
        q[i], qd[i] = p, v
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise MessageError("joint state contains NaN or inf")
    r = ranges or input_ranges()
    check_array("position", q, r.joint_position, joints.SDK_JOINT_NAMES)
    check_array("velocity", qd, r.joint_velocity, joints.SDK_JOINT_NAMES)
    return q, qd


def reading_from_msgs(joint_state, imu, ranges: InputRanges | None = None) -> SensorReading:
    """The SensorReading a JointState + Imu pair carries (inverse of fill_joint_state/fill_imu), every value
    checked against ``ranges`` (default: config/robot.yaml); MessageError names the first bad field."""
    r = ranges or input_ranges()
    q, qd = joint_arrays(joint_state.name, joint_state.position, joint_state.velocity, r)
    o, g = imu.orientation, imu.angular_velocity
    quat = np.array([o.w, o.x, o.y, o.z], dtype=np.float64)
    gyro = np.array([g.x, g.y, g.z], dtype=np.float64)
    if not (np.all(np.isfinite(quat)) and np.all(np.isfinite(gyro))):
        raise MessageError("imu contains NaN or inf")
    check_unit_quaternion("imu orientation", quat, r.quaternion_norm_tolerance)
    check_array("angular_velocity", gyro, r.gyro, ("x", "y", "z"))
    return SensorReading(quat_wxyz=quat, gyro_body=gyro, q_sdk=q, qd_sdk=qd)


@dataclass(frozen=True)
class TargetLimits:
    """Valid joint targets: the joint range widened by ``margin`` rad on both sides, SDK order [rad]; valid
    gains: every entry of a non-empty kp [N m/rad] / kd [N m s/rad] within ``ranges``."""

    low: np.ndarray
    high: np.ndarray
    ranges: InputRanges | None = None


def targets_from_msg(msg, limits: TargetLimits) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(q* (29,), kp or None, kd or None) in SDK order from a JointTargets message.

    Raises MessageError for a wrong length, unknown/repeated names, NaN/inf, or out-of-range values.
    """
    names, pos = list(msg.name), np.asarray(msg.position, dtype=np.float64)
    if len(names) != joints.NUM_JOINTS or pos.shape != (joints.NUM_JOINTS,):
        raise MessageError(
            f"targets need {joints.NUM_JOINTS} names and positions, got {len(names)} and {pos.size}"
        )
    order = np.empty(joints.NUM_JOINTS, dtype=np.intp)
    seen = set()
    for k, name in enumerate(names):
        i = _SDK_INDEX.get(name)
        if i is None or i in seen:
            raise MessageError(f"unknown or repeated joint name '{name}'")
        seen.add(i)
        order[k] = i
    q = np.empty(joints.NUM_JOINTS)
    q[order] = pos
    if not np.all(np.isfinite(q)):
        raise MessageError("targets contain NaN or inf")
    bad = np.flatnonzero((q < limits.low) | (q > limits.high))
    if bad.size:
        i = int(bad[0])
        raise MessageError(
            f"position[{joints.SDK_JOINT_NAMES[i]}] = {q[i]:.3g} rad outside "
            f"[{limits.low[i]:.3g}, {limits.high[i]:.3g}] rad"
        )
    r = limits.ranges or input_ranges()
    gains = []
    for label, values, rng in (("kp", msg.kp, r.kp), ("kd", msg.kd, r.kd)):
        arr = np.asarray(values, dtype=np.float64)
        if arr.size == 0:
            gains.append(None)
            continue
        if arr.shape != (joints.NUM_JOINTS,):
            raise MessageError(f"{label} must be empty or {joints.NUM_JOINTS} values, got {arr.size}")
        g = np.empty(joints.NUM_JOINTS)
        g[order] = arr
        check_array(label, g, rng, joints.SDK_JOINT_NAMES)
        gains.append(g)
    return q, gains[0], gains[1]
