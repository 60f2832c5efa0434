"""Shared fixtures: an isolated, loopback-only ROS environment and processes that are always stopped."""

from __future__ import annotations

import os
import random
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _ros_available() -> bool:
    try:
        import fly_g1_msgs.msg  # noqa: F401
        import rclpy  # noqa: F401
    except ImportError:
        return False
    return shutil.which("ros2") is not None


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for DDS processes: a random ROS_DOMAIN_ID and the project's loopback-only profile."""
    if not _ros_available():
        pytest.skip("ROS environment not set up: run the tests through `make test` (sources env.sh)")
    env = os.environ.copy()
    env["ROS_DOMAIN_ID"] = str(random.randint(1, 101))
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(ROOT / "ros" / "fastdds_loopback.xml")
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    for var in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
        env.pop(var, None)  # LOCALHOST makes rmw_fastrtps bind 0.0.0.0 too; the profile alone is loopback
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def procs():
    """Start processes with ``procs.start(cmd, env)``; every one is stopped at teardown, also on failure."""
    from test_support.processes import ProcessGroup

    group = ProcessGroup()
    try:
        yield group
    finally:
        group.stop_all()
