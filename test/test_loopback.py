"""No socket of the project's processes is bound outside 127.0.0.1 (the loopback-only DDS profile)."""

from __future__ import annotations

import time

import psutil
import pytest

pytestmark = pytest.mark.ros


def _inet_sockets(pid: int) -> list:
    sockets = []
    try:
        root = psutil.Process(pid)
        for proc in [root, *root.children(recursive=True)]:
            sockets += proc.net_connections(kind="inet")
    except psutil.NoSuchProcess:
        pass
    return sockets


def test_node_sockets_bind_only_loopback(ros_env, procs):
    node = procs.start(["ros2", "run", "fly_g1_sim", "intervention_node"], ros_env)
    pub = procs.start(
        ["ros2", "topic", "pub", "-r", "5", "/fly_g1_loop", "std_msgs/msg/String", "{}"], ros_env
    )
    assert node.wait_for_output("started", timeout=20), node.output()
    time.sleep(2.0)  # let discovery open its sockets
    sockets = _inet_sockets(node.proc.pid) + _inet_sockets(pub.proc.pid)
    assert sockets, "expected DDS sockets"
    bad = [
        (s.laddr, s.raddr)
        for s in sockets
        if s.laddr.ip != "127.0.0.1" or (s.raddr and s.raddr.ip != "127.0.0.1")
    ]
    assert not bad, f"sockets off loopback: {bad}"
