"""intervention_node + policy_node (t_graph) over ROS: every intervention service with good and bad requests,
what each policy call got (CoreState), the START/END events with exact steps, the probe and the ros2 CLI.

One graph (policy_node with the shipped untrained checkpoint + intervention_node) serves the module; an
in-test publisher plays the simulator, one observation per policy call, so the call steps are exact. Every
test leaves no intervention in force.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest

from test_support.rosenv import make_ros_env, observation

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parent.parent
PERIOD = 0.02
START, END = 4, 5


class Graph:
    """The running pair of nodes and an in-test client that plays the simulator."""

    def __init__(self, ros, policy, iv) -> None:
        from fly_g1_msgs.msg import CoreState, EpisodeEvent
        from sensor_msgs.msg import Imu, JointState

        from fly_g1_sim.bridge import TOPIC_CORE_STATE, TOPIC_EVENTS, TOPIC_IMU, TOPIC_JOINT_STATES
        from test_support.rosclient import latched_qos

        self.ros, self.policy, self.iv = ros, policy, iv
        self.step = 0
        self.core = ros.collect(TOPIC_CORE_STATE, CoreState, 100)
        self.events = ros.collect(TOPIC_EVENTS, EpisodeEvent, latched_qos())
        self.pub_js = ros.publisher(TOPIC_JOINT_STATES, JointState)
        self.pub_imu = ros.publisher(TOPIC_IMU, Imu)
        for topic in (TOPIC_JOINT_STATES, TOPIC_IMU):
            assert ros.wait_for_subscribers(topic, timeout=20), policy.output()
        assert ros.wait_for_publishers(TOPIC_CORE_STATE, timeout=20), policy.output()
        assert ros.wait_for_publishers(TOPIC_EVENTS, timeout=20), iv.output()

    def call(self):
        """One policy call: publish the next observation, return its CoreState."""
        self.step += 1
        js, imu = observation(self.step * PERIOD)
        self.pub_imu.publish(imu)
        self.pub_js.publish(js)
        step = self.step
        ok = self.ros.wait_until(lambda: any(m.step == step for m in self.core.messages), timeout=10)
        assert ok, f"no core state for step {step}\n{self.policy.output()}"
        return next(m for m in self.core.messages if m.step == step)

    def service(self, srv_type, name: str, request):
        return self.ros.call(srv_type, name, request, timeout=15)

    def event(self, kind: int, reason: str, since: int, step: int | None = None, timeout: float = 5.0):
        """The first event of ``kind`` for ``reason`` (and ``step`` if given) among those received after
        the first ``since`` (a count of ``graph.events``), waiting up to ``timeout``; None if none came."""

        def find():
            found = [
                e
                for e in self.events.messages[since:]
                if e.kind == kind and e.reason == reason and (step is None or e.step == step)
            ]
            return found[0] if found else None

        self.ros.wait_until(lambda: find() is not None, timeout)
        return find()


@pytest.fixture(scope="module")
def graph():
    from test_support.processes import ProcessGroup
    from test_support.rosclient import RosClient

    env = make_ros_env()
    procs = ProcessGroup()
    ros = None
    try:
        policy = procs.start_node("policy_node", env, "policy_node ready", controller="t_graph")
        iv = procs.start_node("intervention_node", env, "intervention_node started")
        ros = RosClient(env)
        g = Graph(ros, policy, iv)
        g.env = env
        g.call()
        yield g
    finally:
        if ros is not None:
            ros.close()
        procs.stop_all()


def _set_reset(graph, on: bool):
    from std_srvs.srv import SetBool

    from fly_g1_policy.intervention_names import SRV_MOTOR_STATE_RESET

    return graph.service(SetBool, SRV_MOTOR_STATE_RESET, SetBool.Request(data=on))


def _substitute(graph, kind: str, calls: int):
    from fly_g1_msgs.srv import Substitute

    from fly_g1_policy.intervention_names import SRV_SUBSTITUTE

    return graph.service(Substitute, SRV_SUBSTITUTE, Substitute.Request(kind=kind, calls=calls))


# ------------------------------------------------------------------------------- motor_state_reset
def test_reset_true_applies_to_following_calls_and_starts_event(graph) -> None:
    try:
        mark = len(graph.events)
        res = _set_reset(graph, True)
        assert res.success and "motor_state_reset=on" in res.message, res.message
        first, second = graph.call(), graph.call()
        assert first.motor_state_reset and second.motor_state_reset
        ev = graph.event(START, "motor_state_reset", since=mark)
        assert ev is not None, graph.iv.output()
        assert ev.step == first.step and math.isclose(ev.time, first.step * PERIOD)
    finally:
        _set_reset(graph, False)


def test_reset_false_restores_and_ends_event_after_last_affected_call(graph) -> None:
    before = len(graph.events)
    _set_reset(graph, True)
    last = graph.call()
    assert graph.event(START, "motor_state_reset", since=before, step=last.step) is not None
    mark = len(graph.events)
    res = _set_reset(graph, False)
    assert res.success and "motor_state_reset=off" in res.message, res.message
    ev = graph.event(END, "motor_state_reset", since=mark)
    assert ev is not None and ev.step == last.step + 1, graph.iv.output()
    assert not graph.call().motor_state_reset


# ------------------------------------------------------------------------------------- substitute
def test_substitute_n_calls_applies_exactly_n_and_ends(graph) -> None:
    mark = len(graph.events)
    res = _substitute(graph, "depth_neg", 2)
    assert res.success and "depth_neg for the next 2 call(s)" in res.message, res.message
    got = [graph.call() for _ in range(3)]
    assert [c.substitution for c in got] == ["depth_neg", "depth_neg", ""]
    start = graph.event(START, "depth_neg", since=mark)
    end = graph.event(END, "depth_neg", since=mark)
    assert start is not None and end is not None, graph.iv.output()
    assert (start.step, end.step) == (got[0].step, got[1].step + 1)


def test_substitute_until_cleared(graph) -> None:
    assert _substitute(graph, "zero_input", -1).success
    assert [graph.call().substitution for _ in range(4)] == ["zero_input"] * 4
    res = _substitute(graph, "clear", 0)
    assert res.success and "substitution=none" in res.message, res.message
    assert graph.call().substitution == ""


@pytest.mark.parametrize(
    ("kind", "calls", "text"),
    [
        ("bogus", 1, "unknown"),
        ("zero_input", 0, "calls = 0 outside [1, 30000]"),
        ("zero_input", -3, "calls = -3"),
    ],
)
def test_substitute_bad_request_is_refused_and_changes_nothing(
    graph, kind: str, calls: int, text: str
) -> None:
    from fly_g1_policy.intervention import valid_kinds

    res = _substitute(graph, kind, calls)
    assert not res.success and text in res.message and "nothing changed" in res.message, res.message
    assert list(res.valid_kinds) == list(valid_kinds())
    assert graph.call().substitution == ""


# ------------------------------------------------------------------------------------------ probe
def test_probe_returns_six_finite_deltas_at_latest_call(graph) -> None:
    from fly_g1_msgs.srv import Probe

    from fly_g1_policy.intervention import KINDS
    from fly_g1_policy.intervention_names import SRV_PROBE

    last = graph.call()
    res = graph.service(Probe, SRV_PROBE, Probe.Request())
    assert res.success, res.message
    assert list(res.kinds) == list(KINDS) and len(res.delta) == 6
    assert all(math.isfinite(d) and d >= 0.0 for d in res.delta) and res.step == last.step


# -------------------------------------------------------------------------------------------- CLI
def test_cli_service_call_toggles_reset(graph) -> None:
    def cli(data: str) -> subprocess.CompletedProcess:
        args = ["ros2", "service", "call", "/fly_g1/intervention/motor_state_reset", "std_srvs/srv/SetBool"]
        return subprocess.run([*args, data], env=graph.env, capture_output=True, text=True, timeout=60)

    try:
        on = cli("{data: true}")
        assert on.returncode == 0 and "success=True" in on.stdout, on.stdout + on.stderr
        assert graph.call().motor_state_reset
    finally:
        off = cli("{data: false}")
    assert off.returncode == 0 and "motor_state_reset=off" in off.stdout, off.stdout + off.stderr


# ----------------------------------------------------------------------------- other controllers
def test_other_controller_refuses_interventions(ros_env, procs) -> None:
    from fly_g1_msgs.srv import Probe
    from std_srvs.srv import SetBool

    from fly_g1_policy.intervention_names import SRV_MOTOR_STATE_RESET, SRV_PROBE
    from test_support.rosclient import RosClient

    procs.start_node("policy_node", ros_env, "policy_node ready", controller="hold")
    procs.start_node("intervention_node", ros_env, "intervention_node started")
    with RosClient(ros_env) as ros:
        res = ros.call(SetBool, SRV_MOTOR_STATE_RESET, SetBool.Request(data=True), timeout=15)
        assert not res.success and "need controller t_graph" in res.message, res.message
        res = ros.call(Probe, SRV_PROBE, Probe.Request(), timeout=15)
        assert not res.success and "'hold'" in res.message, res.message


def test_without_policy_node_the_reply_says_so(ros_env, procs) -> None:
    from std_srvs.srv import SetBool

    from fly_g1_policy.intervention_names import SRV_MOTOR_STATE_RESET
    from test_support.rosclient import RosClient

    procs.start_node("intervention_node", ros_env, "intervention_node started", policy_timeout=1.0)
    with RosClient(ros_env) as ros:
        res = ros.call(SetBool, SRV_MOTOR_STATE_RESET, SetBool.Request(data=True), timeout=15)
    assert not res.success and "policy_node not available" in res.message, res.message
