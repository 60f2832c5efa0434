"""A small in-test rclpy client: its own Context, one node, a SingleThreadedExecutor in a background thread.

Usage::

    with RosClient(ros_env) as ros:
        states = ros.collect("/joint_states", JointState)
        ros.wait_for_publishers("/joint_states", timeout=10)
        ok = ros.wait_until(lambda: len(states) >= 10, timeout=5)
        res = ros.call(SetBool, "/sim_node/set_pause", SetBool.Request(data=True), timeout=5)

The client is always shut down by ``close()`` (or leaving the ``with`` block), also after a failure.
:class:`Responder` is the trivial lockstep policy: it answers each ``/joint_states`` observation with the
spawn/hold targets (or whatever ``targets_for(step)`` returns).
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from fly_g1_study.ros_client import GraphClient

POLICY_HZ = 50.0
_counter = itertools.count()

# The process-level DDS settings ros_env chooses (Fast DDS reads them when the first participant starts).
_PROCESS_VARS = ("RMW_IMPLEMENTATION", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def stamp_sec(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def latched_qos(depth: int = 100):
    """Reliable + transient-local QoS (to receive what sim_node latches: events, /cmd_vel)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )


class Collected:
    """Messages received on one topic, with their wall receive times (``time.monotonic``), thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._items: list[tuple[float, Any]] = []

    def _add(self, msg) -> None:
        with self._lock:
            self._items.append((time.monotonic(), msg))

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)

    @property
    def messages(self) -> list[Any]:
        with self._lock:
            return [m for _, m in self._items]

    @property
    def items(self) -> list[tuple[float, Any]]:
        with self._lock:
            return list(self._items)

    def last(self):
        with self._lock:
            return self._items[-1][1] if self._items else None

    def clear(self) -> None:
        with self._lock:
            self._items.clear()


class RosClient(GraphClient):
    """One rclpy node in its own Context on ``env['ROS_DOMAIN_ID']``, spun in a background thread (the
    study's :class:`~fly_g1_study.ros_client.GraphClient`, as a visible node, plus test helpers)."""

    def __init__(self, env: dict[str, str], name: str | None = None) -> None:
        for var in _PROCESS_VARS:
            if var in env:
                os.environ[var] = env[var]
        super().__init__(
            int(env["ROS_DOMAIN_ID"]),
            name or f"fly_g1_test_client_{os.getpid()}_{next(_counter)}",
            hidden=False,
        )

    # ------------------------------------------------------------------ topics
    def collect(self, topic: str, msg_type, qos: Any = 10, callback: Callable[[Any], None] | None = None):
        """Subscribe ``topic``; returns a :class:`Collected` that fills as messages arrive."""
        box = Collected()

        def on_msg(msg) -> None:
            box._add(msg)
            if callback is not None:
                callback(msg)

        self.node.create_subscription(msg_type, topic, on_msg, qos)
        return box

    def publisher(self, topic: str, msg_type, qos: Any = 10):
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 15.0) -> bool:
        return self.wait_until(lambda: self.node.count_publishers(topic) >= count, timeout)

    def wait_for_subscribers(self, topic: str, count: int = 1, timeout: float = 15.0) -> bool:
        return self.wait_until(lambda: self.node.count_subscribers(topic) >= count, timeout)

    # ------------------------------------------------------------------ services
    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        """Call service ``name``; waits for it to appear and for the answer, else raises TimeoutError."""
        return super().call(srv_type, name, request, timeout)

    # ------------------------------------------------------------------ waiting
    @staticmethod
    def wait_until(predicate: Callable[[], bool], timeout: float, interval: float = 0.02) -> bool:
        end = time.monotonic() + timeout
        while True:
            if predicate():
                return True
            if time.monotonic() >= end:
                return False
            time.sleep(interval)


def wait_quiet(box: Collected, quiet: float, timeout: float) -> bool:
    """Wait until ``box`` receives nothing during ``quiet`` [s] (what was in flight has arrived), at most
    ``timeout`` [s]; False if messages kept coming."""
    end = time.monotonic() + timeout
    while True:
        n = len(box)
        time.sleep(quiet)
        if len(box) == n:
            return True
        if time.monotonic() >= end:
            return False


def hold_targets() -> np.ndarray:
    """The spawn/hold targets (29,) rad, SDK order: the action map of a zero action."""
    from fly_g1_sim.interface import targets_from_action15

    return np.asarray(targets_from_action15(np.zeros(15)), dtype=np.float64)


def joint_targets(step: int, stamp, positions, names=None):
    """A fly_g1_msgs/JointTargets answering the observation ``stamp`` (policy call ``step``)."""
    from fly_g1_msgs.msg import JointTargets

    from fly_g1_sim.joints import SDK_JOINT_NAMES

    msg = JointTargets()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp.sec, stamp.nanosec
    msg.step = int(step)
    msg.name = list(SDK_JOINT_NAMES if names is None else names)
    msg.position = [float(v) for v in positions]
    return msg


class Responder:
    """Trivial lockstep policy: answer every /joint_states observation with valid JointTargets.

    ``step`` = round(stamp * 50) (the sim's policy call index since the last reset), ``header.stamp`` = the
    observation's stamp, names = the 29 SDK names, positions = ``targets_for(step)`` (default: the
    spawn/hold targets). ``targets_for`` may return None to leave a step unanswered, or a list of
    messages to publish instead (e.g. bad ones). ``answered`` counts the valid answers sent.
    """

    def __init__(self, client: RosClient, targets_for: Callable[[int, Any], Any] | None = None) -> None:
        from fly_g1_msgs.msg import JointTargets
        from sensor_msgs.msg import JointState

        from fly_g1_sim.bridge import TOPIC_JOINT_STATES, TOPIC_TARGETS

        self.enabled = True
        self.answered = 0
        self.steps: list[int] = []
        self._hold = hold_targets()
        self._targets_for = targets_for
        self._pub = client.publisher(TOPIC_TARGETS, JointTargets, 10)
        self.observations = client.collect(TOPIC_JOINT_STATES, JointState, 10, callback=self._on_obs)
        self.topic = TOPIC_TARGETS

    def _on_obs(self, msg) -> None:
        if not self.enabled:
            return
        step = round(stamp_sec(msg.header.stamp) * POLICY_HZ)
        out = self._hold if self._targets_for is None else self._targets_for(step, msg)
        if out is None:
            return
        if isinstance(out, list):  # prepared messages (the caller chose step/stamp/names)
            for m in out:
                self._pub.publish(m)
            return
        self._pub.publish(joint_targets(step, msg.header.stamp, out))
        self.answered += 1
        self.steps.append(step)
