"""Bad input at every edge, against live nodes on loopback: out-of-range commands, gains and step counts are
rejected, counted and change nothing; `ros2 topic pub` reaches policy_node; the verbs report QoS and type
mismatches; a lost policy and an ended episode are announced; a burst of bad targets is counted in full."""

from __future__ import annotations

import json
import subprocess

import pytest

pytestmark = pytest.mark.ros


def ros2(env, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], env=env, capture_output=True, text=True, timeout=timeout)


def stats(ros, node: str) -> dict[str, dict[str, int]]:
    from std_srvs.srv import Trigger

    res = ros.call(Trigger, f"/{node}/input_stats", Trigger.Request(), timeout=15)
    assert res.success, res
    return json.loads(res.message)


def start_sim(procs, env, **params):
    params.setdefault("hold_for_policy", False)  # tests without a policy: the episode runs
    return procs.start_node("sim_node", env, "sim_node ready", timeout=40, error_throttle=0.0, **params)


def test_topic_pub_with_default_qos_reaches_policy_and_range_is_checked(ros_env, procs, ros):
    policy = procs.start_node(
        "policy_node", ros_env, "policy_node ready", controller="hold", error_throttle=0.0
    )
    assert ros.wait_for_subscribers("/cmd_vel", timeout=20), policy.output()
    good = ros2(
        ros_env, "topic", "pub", "--once", "/cmd_vel", "geometry_msgs/msg/Twist", "{linear: {x: 0.7}}"
    )
    assert good.returncode == 0, good.stderr
    assert "incompatible QoS" not in good.stderr, good.stderr
    assert ros.wait_until(lambda: stats(ros, "policy_node")["/cmd_vel"]["received"] >= 1, 15), policy.output()
    bad = ros2(
        ros_env, "topic", "pub", "--once", "/cmd_vel", "geometry_msgs/msg/Twist", "{linear: {x: 100.0}}"
    )
    assert bad.returncode == 0, bad.stderr
    needle = "rejected /cmd_vel (1 so far): linear.x = 100 m/s outside [-2, 2] m/s"
    assert policy.wait_for_output(needle, timeout=15), policy.output()
    counts = stats(ros, "policy_node")["/cmd_vel"]
    assert counts["received"] == 2 and counts["rejected"] == 1, counts
    assert policy.proc.poll() is None


def test_topic_pub_warns_about_an_incompatible_subscription(ros_env, ros):
    from std_msgs.msg import String

    from test_support.rosclient import latched_qos

    ros.collect("/qos_probe", String, latched_qos())  # transient-local: a volatile publisher cannot serve it
    result = ros2(ros_env, "topic", "pub", "--once", "/qos_probe", "std_msgs/msg/String", "{data: hi}")
    assert result.returncode == 0, result.stderr
    assert "requesting incompatible QoS" in result.stderr and "DURABILITY" in result.stderr, result.stderr


@pytest.mark.parametrize(
    ("srv", "values", "needle"),
    [
        ("fly_g1_msgs/srv/Reset", "{terrain: 5}", "field 'terrain' (string) expects a string"),
        ("fly_g1_msgs/srv/Substitute", "{calls: 1.5}", "field 'calls' (int32) expects an integer"),
        ("fly_g1_msgs/srv/Substitute", "{calls: 4294967295}", "outside [-2147483648, 2147483647]"),
        ("fly_g1_msgs/srv/Reset", "{seed: -1}", "field 'seed' (uint32) = -1 outside"),
        ("std_srvs/srv/SetBool", "{data: 1}", "field 'data' (boolean) expects true or false"),
        ("std_srvs/srv/SetBool", "{data: notabool}", "expects true or false, got 'notabool'"),
    ],
)
def test_service_call_type_mismatch_is_one_line_error_rc_1(ros_env, srv: str, values: str, needle: str):
    result = ros2(ros_env, "service", "call", "/nobody", srv, values, "--timeout", "2")
    assert result.returncode == 1, (result.returncode, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and needle in lines[0], result.stderr


def test_reset_with_float_string_reaches_the_node_and_is_refused(ros_env, procs):
    sim = start_sim(procs, ros_env, start_paused=True)
    args = ("service", "call", "/sim_node/reset", "fly_g1_msgs/srv/Reset", "{terrain: flat, speed: 1.0e9}")
    result = ros2(ros_env, *args, "--timeout", "20")
    assert result.returncode == 0, result.stderr
    assert "speed = 1e+09 m/s outside [-2, 2] m/s; nothing changed" in result.stdout, result.stdout
    assert sim.proc.poll() is None


def test_step_simulation_beyond_bound_is_refused_at_once_and_next_call_answers(ros_env, procs, ros):
    from fly_g1_msgs.srv import StepSimulation

    sim = start_sim(procs, ros_env, start_paused=True)
    srv = "/sim_node/step_simulation"
    res = ros.call(StepSimulation, srv, StepSimulation.Request(steps=1_000_000_000), timeout=15)
    assert not res.success and "steps = 1000000000 outside [0, 1500]" in res.message, res
    res = ros.call(StepSimulation, srv, StepSimulation.Request(steps=5), timeout=15)
    assert res.success and res.message == "advanced 5 of 5 steps, at step 5", res
    assert stats(ros, "sim_node")["~/step_simulation"] == {"received": 2, "rejected": 1, "lost": 0}
    assert sim.proc.poll() is None


def test_set_pause_during_a_step_call_cancels_the_rest_and_it_answers(ros_env, procs, ros):
    from fly_g1_msgs.srv import StepSimulation
    from std_srvs.srv import SetBool

    start_sim(procs, ros_env, start_paused=True)
    client = ros.node.create_client(StepSimulation, "/sim_node/step_simulation")
    assert client.wait_for_service(timeout_sec=15)
    future = client.call_async(StepSimulation.Request(steps=1500))  # 30 s of realtime periods
    assert ros.wait_until(lambda: stats(ros, "sim_node")["~/step_simulation"]["received"] == 1, 15)
    res = ros.call(SetBool, "/sim_node/set_pause", SetBool.Request(data=True), timeout=10)
    assert res.success
    assert ros.wait_until(future.done, timeout=10), "the step call did not answer after ~/set_pause"
    answer = future.result()
    assert not answer.success and "cancelled by ~/set_pause or ~/reset" in answer.message, answer
    done = int(answer.message.split()[1])
    assert 0 <= done < 1500, answer
    res = ros.call(StepSimulation, "/sim_node/step_simulation", StepSimulation.Request(steps=2), timeout=15)
    assert res.success and res.message.startswith("advanced 2 of 2 steps"), res


def test_out_of_range_gains_rejected_counted_and_logged(ros_env, procs, ros):
    from fly_g1_msgs.msg import JointTargets
    from sensor_msgs.msg import JointState

    from test_support.rosclient import hold_targets, joint_targets

    sim = start_sim(procs, ros_env, start_paused=True)
    pub = ros.publisher("/fly_g1/joint_targets", JointTargets)
    ros.collect("/joint_states", JointState)
    assert ros.wait_for_subscribers("/fly_g1/joint_targets", timeout=20), sim.output()
    for kp in (1e12, 1.7e308, 0.0):
        msg = joint_targets(0, JointState().header.stamp, hold_targets())
        msg.kp, msg.kd = [kp] * 29, [1.0] * 29
        pub.publish(msg)
    assert ros.wait_until(lambda: stats(ros, "sim_node")["/fly_g1/joint_targets"]["rejected"] == 3, 20)
    assert "kp[left_hip_pitch_joint] = 1e+12 N m/rad outside [1, 1e+03] N m/rad" in sim.output()
    assert "kp[left_hip_pitch_joint] = 0 N m/rad outside" in sim.output()


def test_lost_policy_is_warned_in_realtime(ros_env, procs):
    sim = start_sim(procs, ros_env, mode="realtime", policy_lost_periods=10)
    assert sim.wait_for_output("no joint targets for 10 policy periods", timeout=30), sim.output()
    assert "policy lost? holding the last targets" in sim.output()


def test_targets_after_the_end_are_ignored_with_a_warning(ros_env, procs, ros):
    from fly_g1_msgs.msg import EpisodeEvent

    from test_support.rosclient import Responder, latched_qos

    events = ros.collect("/fly_g1/events", EpisodeEvent, latched_qos())
    sim = start_sim(procs, ros_env, mode="realtime", max_steps=25, end_on_termination=True)
    responder = Responder(ros)
    assert ros.wait_for_subscribers(responder.topic, timeout=20), sim.output()
    assert ros.wait_until(lambda: any(e.kind in (1, 2, 3) for e in events.messages), 30), sim.output()
    assert sim.wait_for_output("episode is over (ended at step", timeout=20), sim.output()
    assert "targets ignored; call ~/reset" in sim.output()


def test_burst_of_bad_targets_is_counted_in_full(ros_env, procs, ros):
    """10,000 bad targets: every message sim_node took is counted as rejected; what the transport dropped
    is its lost figure (not asserted: it depends on the machine's load)."""
    from fly_g1_msgs.msg import JointTargets

    from test_support.rosclient import latched_qos

    sim = start_sim(procs, ros_env, start_paused=True)
    pub = ros.publisher("/fly_g1/joint_targets", JointTargets, latched_qos(depth=1000))
    assert ros.wait_for_subscribers("/fly_g1/joint_targets", timeout=20), sim.output()
    bad = JointTargets(name=["nope"], position=[0.0])
    sent = 10_000
    for _ in range(sent):
        pub.publish(bad)

    def settled() -> bool:
        first = stats(ros, "sim_node")["/fly_g1/joint_targets"]
        ros.wait_until(lambda: False, 1.0)
        return first == stats(ros, "sim_node")["/fly_g1/joint_targets"] and first["received"] > 0

    assert ros.wait_until(settled, timeout=120), sim.output()
    counts = stats(ros, "sim_node")["/fly_g1/joint_targets"]
    assert counts["rejected"] == counts["received"], counts
    assert 0 < counts["received"] <= sent, counts
    assert sim.proc.poll() is None
