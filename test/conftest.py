"""Shared fixtures: an isolated, loopback-only ROS environment, processes that are always stopped, and a
two-node loopback Ray cluster."""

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


@pytest.fixture(scope="module")
def ray_cluster(request, tmp_path_factory) -> dict:
    """A head (1 CPU) and a worker node (1 CPU) on 127.0.0.1: ``{"address", "head", "worker", "join"}``;
    ``join(name)`` adds a node of 1 CPU. Every node is stopped at teardown, also on failure."""
    from test_support.requires import require_module

    require_module("ray")  # skipped without Ray, failed under CI=true
    from fly_g1_sim.ray_cluster import start_head, start_worker

    logs = tmp_path_factory.mktemp("ray_logs")
    nodes: dict = {}

    def stop() -> None:
        for node in reversed(list(nodes.values())):
            node.stop()

    request.addfinalizer(stop)
    nodes["head"], address = start_head(1, 128, logs)

    def join(name: str):
        nodes[name] = start_worker(address, 1, 128, logs, name)
        return nodes[name]

    join("worker")
    return {"address": address, "join": join, **nodes}
