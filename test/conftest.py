"""Shared fixtures: an isolated, loopback-only ROS environment and processes that are always stopped."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for DDS processes: a random ROS_DOMAIN_ID and the project's loopback-only profile."""
    from test_support.rosenv import make_ros_env

    return make_ros_env()


@pytest.fixture
def ros(ros_env):
    """A DDS client (:class:`test_support.rosclient.RosClient`) on ``ros_env``, closed at teardown."""
    from test_support.rosclient import RosClient

    client = RosClient(ros_env)
    try:
        yield client
    finally:
        client.close()


@pytest.fixture
def procs():
    """Start processes with ``procs.start(cmd, env)``; every one is stopped at teardown, also on failure."""
    from test_support.processes import ProcessGroup

    group = ProcessGroup()
    try:
        yield group
    finally:
        group.stop_all()
