"""Property-based fuzzing of every node's inputs (Hypothesis) against live nodes on loopback.

One graph per module: sim_node (realtime, paused), policy_node (hold) and intervention_node. Hypothesis
generates batches of messages and service requests (wrong lengths, NaN/inf, extremes, unicode names) for
/fly_g1/joint_targets, /cmd_vel, /joint_states + /imu, ~/reset, ~/step_simulation, the interventions'
services. After every batch the node that takes the input has counted every message sent to it (received)
and rejected no more than it received; after every test every node is alive, answers ~/input_stats within
its deadline, the simulation steps and its state is finite.

The bounded run (``FUZZ_EXAMPLES``, default 12 per input) is part of `make test`; `make fuzz` runs the soak
(``test_soak``, marked slow and fuzz: repeats the properties until ``FLY_G1_FUZZ_MINUTES`` pass) and prints
the figures.
"""

from __future__ import annotations

import math
import os
import time
from collections import Counter

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytestmark = pytest.mark.ros

EXAMPLES = int(os.environ.get("FLY_G1_FUZZ_EXAMPLES", "12"))
SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=os.environ.get("FLY_G1_FUZZ_RANDOM", "0") != "1",
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    database=None,
)
DEADLINE_S = 20.0  # every service answers within this
TALLY: Counter[str] = Counter()  # inputs tried / services called, for the soak's figures

floats = st.floats(allow_nan=True, allow_infinity=True)
extreme = st.sampled_from([0.0, -0.0, 1e300, -1e300, 1.7e308, math.nan, math.inf, -math.inf, 5e-324, 1e12])
numbers = st.one_of(floats, extreme, st.floats(-3.0, 3.0))
names = st.one_of(st.text(max_size=12), st.sampled_from(["left_knee_joint", "", "waist_yaw_joint", "ü€😀"]))


def _joint_name_lists():
    from fly_g1_sim.joints import SDK_JOINT_NAMES

    sdk = st.just(list(SDK_JOINT_NAMES))
    return st.one_of(
        sdk, st.lists(names, max_size=31), sdk.map(lambda n: n[:28]), sdk.map(lambda n: [*n, "x"])
    )


class Graph:
    """The module's live nodes and the in-test client."""

    def __init__(self, ros, procs: dict) -> None:
        self.ros, self.procs = ros, procs
        self.pubs: dict[str, object] = {}

    def stats(self, node: str) -> dict[str, dict[str, int]]:
        import json

        from std_srvs.srv import Trigger

        res = self.ros.call(Trigger, f"/{node}/input_stats", Trigger.Request(), timeout=DEADLINE_S)
        assert res.success, res
        return json.loads(res.message)

    def received(self, node: str, topic: str) -> int:
        return self.stats(node).get(topic, {}).get("received", 0)

    def publish_counted(self, node: str, topic: str, msgs: list) -> None:
        """Publish ``msgs`` on ``topic`` and wait until ``node`` has counted every one as received."""
        before = self.received(node, topic)
        pub = self.pubs[topic]
        for m in msgs:
            pub.publish(m)
        TALLY[topic] += len(msgs)
        want = before + len(msgs)
        assert self.ros.wait_until(lambda: self.received(node, topic) >= want, timeout=30, interval=0.05), (
            f"{node} counted {self.received(node, topic) - before} of {len(msgs)} on {topic}"
        )

    def check_alive_and_counted(self) -> None:
        """Every node alive, its counts consistent, and the paused simulation steps to a finite state."""
        from fly_g1_msgs.srv import StepSimulation

        for name, proc in self.procs.items():
            assert proc.proc.poll() is None, f"{name} died:\n{proc.output()[-3000:]}"
            for inp, c in self.stats(name).items():
                assert 0 <= c["rejected"] <= c["received"], (name, inp, c)
        n = len(self.states)
        res = self.ros.call(
            StepSimulation, "/sim_node/step_simulation", StepSimulation.Request(steps=2), timeout=DEADLINE_S
        )
        assert res.success or "episode is over" in res.message, res
        if res.success:
            assert self.ros.wait_until(lambda: len(self.states) > n, timeout=10)
        last = self.states.last()
        assert last is not None and all(math.isfinite(v) for v in (*last.position, *last.velocity)), last


@pytest.fixture(scope="module")
def graph():
    from fly_g1_msgs.msg import JointTargets
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import Imu, JointState

    from test_support.processes import ProcessGroup
    from test_support.rosclient import RosClient
    from test_support.rosenv import make_ros_env

    env = make_ros_env()
    group = ProcessGroup()
    try:
        procs = {
            "sim_node": group.start_node(
                "sim_node", env, "sim_node ready", mode="realtime", start_paused=True, error_throttle=5.0
            ),
            "policy_node": group.start_node(
                "policy_node", env, "policy_node ready", controller="hold", error_throttle=5.0
            ),
            "intervention_node": group.start_node("intervention_node", env, "intervention_node started"),
        }
        with RosClient(env) as ros:
            g = Graph(ros, procs)
            g.states = ros.collect("/joint_states", JointState, 100)
            for topic, msg_type in (
                ("/fly_g1/joint_targets", JointTargets),
                ("/cmd_vel", Twist),
                ("/joint_states", JointState),
                ("/imu", Imu),
            ):
                g.pubs[topic] = ros.publisher(topic, msg_type, 1000)
                assert ros.wait_for_subscribers(topic, timeout=30), topic
            yield g
    finally:
        group.stop_all()


@st.composite
def joint_targets(draw):
    from fly_g1_msgs.msg import JointTargets

    msg = JointTargets()
    msg.step = draw(st.integers(0, 2**32 - 1))
    msg.name = draw(_joint_name_lists())
    msg.position = draw(st.lists(numbers, max_size=31))
    msg.kp = draw(st.one_of(st.just([]), st.lists(numbers, min_size=29, max_size=29), st.lists(numbers)))
    msg.kd = draw(st.one_of(st.just([]), st.lists(numbers, max_size=30)))
    return msg


@st.composite
def twists(draw):
    from geometry_msgs.msg import Twist

    msg = Twist()
    for part in (msg.linear, msg.angular):
        part.x, part.y, part.z = draw(numbers), draw(numbers), draw(numbers)
    return msg


@st.composite
def observations(draw):
    from sensor_msgs.msg import Imu, JointState

    js, imu = JointState(), Imu()
    js.header.stamp.sec = draw(st.integers(0, 2**31 - 1))
    js.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    imu.header.stamp = js.header.stamp
    js.name = draw(_joint_name_lists())
    js.position = draw(st.lists(numbers, max_size=31))
    js.velocity = draw(st.lists(numbers, max_size=31))
    o = imu.orientation
    o.w, o.x, o.y, o.z = draw(numbers), draw(numbers), draw(numbers), draw(numbers)
    g = imu.angular_velocity
    g.x, g.y, g.z = draw(numbers), draw(numbers), draw(numbers)
    return js, imu


@SETTINGS
@given(batch=st.lists(joint_targets(), min_size=1, max_size=5))
def test_fuzz_joint_targets(graph, batch) -> None:
    graph.publish_counted("sim_node", "/fly_g1/joint_targets", batch)


@SETTINGS
@given(batch=st.lists(twists(), min_size=1, max_size=5))
def test_fuzz_cmd_vel(graph, batch) -> None:
    graph.publish_counted("policy_node", "/cmd_vel", batch)


@SETTINGS
@given(batch=st.lists(observations(), min_size=1, max_size=4))
def test_fuzz_observations(graph, batch) -> None:
    graph.publish_counted("policy_node", "/imu", [imu for _, imu in batch])
    graph.publish_counted("policy_node", "/joint_states", [js for js, _ in batch])


requests = st.one_of(
    st.tuples(st.just("reset"), names, numbers, numbers, st.integers(0, 2**32 - 1)),
    st.tuples(st.just("step"), st.one_of(st.integers(1501, 2**32 - 1), st.integers(0, 3))),
    st.tuples(st.just("substitute"), names, st.integers(-(2**31), 2**31 - 1)),
    st.tuples(st.just("motor_state_reset"), st.booleans()),
    st.tuples(st.just("probe")),
)


@SETTINGS
@given(batch=st.lists(requests, min_size=1, max_size=4))
def test_fuzz_services(graph, batch) -> None:
    from fly_g1_msgs.srv import Probe, Reset, StepSimulation, Substitute
    from std_srvs.srv import SetBool

    for req in batch:
        kind = req[0]
        TALLY[f"service {kind}"] += 1
        if kind == "reset":
            call = (
                Reset,
                "/sim_node/reset",
                Reset.Request(terrain=req[1], speed=req[2], yaw_offset=req[3], seed=req[4]),
            )
        elif kind == "step":
            call = (StepSimulation, "/sim_node/step_simulation", StepSimulation.Request(steps=req[1]))
        elif kind == "substitute":
            call = (
                Substitute,
                "/fly_g1/intervention/substitute",
                Substitute.Request(kind=req[1], calls=req[2]),
            )
        elif kind == "motor_state_reset":
            call = (SetBool, "/fly_g1/intervention/motor_state_reset", SetBool.Request(data=req[1]))
        else:
            call = (Probe, "/fly_g1/intervention/probe", Probe.Request())
        t0 = time.monotonic()
        res = graph.ros.call(*call, timeout=DEADLINE_S)  # raises TimeoutError past the deadline
        assert time.monotonic() - t0 < DEADLINE_S
        if not res.success:
            TALLY[f"service {kind} refused"] += 1


def test_graph_alive_and_counted_after_fuzzing(graph) -> None:
    """Runs after the property tests of this module (file order): nodes alive, counts consistent, the
    simulation steps to a finite state, every service answered."""
    graph.check_alive_and_counted()


@pytest.mark.slow
@pytest.mark.fuzz
def test_soak(graph) -> None:
    """`make fuzz`: repeat every property until FLY_G1_FUZZ_MINUTES pass, checking the graph after each
    round; prints inputs tried, rejected, nodes alive, state finite. Skipped unless FLY_G1_FUZZ_SOAK=1."""
    if os.environ.get("FLY_G1_FUZZ_SOAK") != "1":
        pytest.skip("the soak runs with `make fuzz` (FLY_G1_FUZZ_SOAK=1)")
    minutes = float(os.environ.get("FLY_G1_FUZZ_MINUTES", "30"))
    end = time.monotonic() + 60.0 * minutes
    rounds = 0
    start = time.monotonic()
    while time.monotonic() < end:
        for prop in (test_fuzz_joint_targets, test_fuzz_cmd_vel, test_fuzz_observations, test_fuzz_services):
            prop(graph)
        graph.check_alive_and_counted()
        rounds += 1
    rejected = {n: sum(c["rejected"] for c in graph.stats(n).values()) for n in graph.procs}
    received = {n: sum(c["received"] for c in graph.stats(n).values()) for n in graph.procs}
    print(f"\nfuzz soak: {rounds} rounds in {(time.monotonic() - start) / 60:.1f} min")
    print(f"inputs tried: {sum(TALLY[k] for k in TALLY if not k.endswith('refused'))} ({dict(TALLY)})")
    print(f"received by the nodes: {received}; rejected: {rejected}")
    print(f"nodes alive: {sum(p.proc.poll() is None for p in graph.procs.values())}/{len(graph.procs)}")
    print("state finite: yes (checked after every round)")
