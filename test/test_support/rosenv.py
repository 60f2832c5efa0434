"""The isolated, loopback-only ROS environment of the tests, and a valid observation message pair."""

from __future__ import annotations

import os
import random
import shutil
from pathlib import Path

import numpy as np

from test_support.requires import skip_or_fail

ROOT = Path(__file__).resolve().parents[2]
NOT_SET_UP = "ROS environment not set up: run the tests through `make test` (sources env.sh)"


def ros_available() -> bool:
    try:
        import fly_g1_msgs.msg  # noqa: F401
        import rclpy  # noqa: F401
    except ImportError:
        return False
    return shutil.which("ros2") is not None


def require_ros() -> None:
    """Skip the calling test when the ROS environment (rclpy, the project's messages, ``ros2``) is
    missing; under ``CI=true`` fail it instead (CI must run every ROS test)."""
    if not ros_available():
        skip_or_fail(NOT_SET_UP)


def make_ros_env() -> dict[str, str]:
    """Environment for DDS processes: a random ROS_DOMAIN_ID and the project's loopback-only profile
    (:func:`require_ros` first: skipped, or failed under CI, when the ROS environment is missing)."""
    require_ros()
    env = os.environ.copy()
    env["ROS_DOMAIN_ID"] = str(random.randint(1, 101))
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(ROOT / "ros" / "fastdds_loopback.xml")
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    for var in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
        env.pop(var, None)  # LOCALHOST makes rmw_fastrtps bind 0.0.0.0 too; the profile alone is loopback
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def observation(t: float):
    """A valid (JointState, Imu) pair at sim time ``t``: zero joint angles, upright, at rest."""
    from sensor_msgs.msg import Imu, JointState

    from fly_g1_sim.bridge import fill_imu, fill_joint_state, sec_to_stamp
    from fly_g1_sim.interface import SensorReading

    reading = SensorReading(
        quat_wxyz=np.array([1.0, 0.0, 0.0, 0.0]),
        gyro_body=np.zeros(3),
        q_sdk=np.zeros(29),
        qd_sdk=np.zeros(29),
    )
    js, imu = JointState(), Imu()
    sec_to_stamp(t, js.header.stamp)
    imu.header.stamp = js.header.stamp
    fill_joint_state(js, reading, np.zeros(29))
    fill_imu(imu, reading, np.array([0.0, 0.0, 9.81]), "imu_in_pelvis")
    return js, imu
