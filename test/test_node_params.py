"""Node parameters over DDS: start-up values checked, run-time changes through the standard parameter
services (`ros2 param`) validated and put in force, read-only ones refused."""

from __future__ import annotations

import subprocess

import pytest

pytestmark = pytest.mark.ros


def ros2_param(env, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", "param", *args], env=env, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(
    ("arg", "needle"),
    [
        ("speed:=100.0", "speed = 100 m/s outside [-2, 2] m/s"),
        ("mode:=banana", "mode = 'banana' is not one of: realtime, lockstep"),
        ("max_steps:=-5", "max_steps = -5 outside [0, 1000000000]"),
    ],
)
def test_a_bad_start_up_parameter_stops_sim_node_with_a_clear_error(ros_env, procs, arg, needle):
    sim = procs.start(["ros2", "run", "fly_g1_sim", "sim_node", "--ros-args", "-p", arg], ros_env)
    assert sim.proc.wait(timeout=60) == 1, sim.output()
    assert f"sim_node: error: bad parameter: {needle}" in sim.output()
    assert "Traceback" not in sim.output()


def test_sim_node_parameters_are_validated_and_put_in_force(ros_env, procs, ros):
    from fly_g1_msgs.srv import StepSimulation

    sim = procs.start_node("sim_node", ros_env, "sim_node ready", mode="realtime", start_paused=True)
    for name, value, needle in (
        ("mode", "banana", "read-only parameter: mode"),
        ("speed", "nan", "read-only parameter: speed"),
        ("max_steps", "-5", "out of range"),
        ("lockstep_timeout", ".nan", "out of range"),
    ):
        res = ros2_param(ros_env, "set", "/sim_node", name, value)
        assert res.returncode == 1 and needle in res.stderr, (name, res.stdout, res.stderr)
    res = ros2_param(ros_env, "get", "/sim_node", "max_steps")
    assert res.stdout.strip() == "Integer value is: 0", res
    res = ros2_param(ros_env, "set", "/sim_node", "max_steps", "3")
    assert res.returncode == 0 and res.stdout.strip() == "Set parameter successful", res
    assert ros2_param(ros_env, "get", "/sim_node", "max_steps").stdout.strip() == "Integer value is: 3"
    # in force: the episode now ends at step 3
    step = ros.call(StepSimulation, "/sim_node/step_simulation", StepSimulation.Request(steps=5), 30)
    assert not step.success and step.message.startswith("advanced 3 of 5 steps, at step 3"), step
    dump = ros2_param(ros_env, "dump", "/sim_node")
    assert dump.stdout.startswith("/sim_node:\n  ros__parameters:\n"), dump
    assert "    max_steps: 3\n" in dump.stdout and "    mode: realtime\n" in dump.stdout
    names = ros2_param(ros_env, "list", "/sim_node").stdout.split()
    assert {"max_steps", "mode", "speed", "hold_for_policy"} <= set(names), names
    assert sim.proc.poll() is None


def test_policy_node_motor_state_reset_needs_t_graph_and_commands_their_range(ros_env, procs):
    procs.start_node("policy_node", ros_env, "policy_node ready", controller="hold")
    res = ros2_param(ros_env, "set", "/policy_node", "motor_state_reset", "true")
    assert res.returncode == 1 and "interventions need controller t_graph" in res.stderr, res
    assert ros2_param(ros_env, "get", "/policy_node", "motor_state_reset").stdout.strip() == (
        "Boolean value is: False"
    )
    res = ros2_param(ros_env, "set", "/policy_node", "command_vx", "5.0")
    assert res.returncode == 1 and "out of range" in res.stderr, res
    res = ros2_param(ros_env, "set", "/policy_node", "command_vx", "0.3")
    assert res.returncode == 0, res


def test_policy_node_motor_state_reset_parameter_takes_effect(ros_env, procs, ros):
    """t_graph: setting the parameter switches the reset on, as the service does: the next call's
    /fly_g1/core_state says it acted."""
    from fly_g1_msgs.msg import CoreState
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import Imu, JointState

    from test_support.rosenv import observation

    procs.start_node("policy_node", ros_env, "policy_node ready", timeout=90)
    value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)
    request = SetParameters.Request(parameters=[Parameter(name="motor_state_reset", value=value)])
    res = ros.call(SetParameters, "/policy_node/set_parameters", request, timeout=20)
    assert res.results[0].successful, res
    core = ros.collect("/fly_g1/core_state", CoreState)
    pub_js, pub_imu = ros.publisher("/joint_states", JointState), ros.publisher("/imu", Imu)
    assert ros.wait_for_subscribers("/imu", timeout=20)

    def answered() -> bool:
        js, imu = observation(0.0)
        pub_js.publish(js)
        pub_imu.publish(imu)
        return ros.wait_until(lambda: len(core) > 0, timeout=0.5)

    assert ros.wait_until(answered, timeout=20), "no core state"
    assert core.last().motor_state_reset is True


def test_random_parameter_values_are_accepted_exactly_when_their_rule_accepts_them(ros_env, procs, ros):
    """Fuzz of the parameter services: random values (NaN, inf, out of range, wrong types) for every
    parameter that may change while running; each reply agrees with the pure rule, the value read back
    is the last accepted one, and the node stays up."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter, parameter_value_to_python

    from fly_g1_sim.node_config import node_defaults
    from fly_g1_sim.param_rules import change_problem, sim_rules

    rules = sim_rules(node_defaults("sim", "sim_node"))
    live = sorted(n for n, r in rules.items() if not r.read_only and r.kind in (int, float))
    sim = procs.start_node("sim_node", ros_env, "sim_node ready", mode="lockstep", start_paused=True)
    values = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(-10.0, 100.0),
        st.integers(-(2**40), 2**40),
        st.integers(-5, 100),
    )

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
    @given(name=st.sampled_from(live), value=values)
    def check(name, value):
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        result = ros.call(SetParameters, "/sim_node/set_parameters", request, timeout=20).results[0]
        problem = change_problem(rules, name, value)
        # rclpy refuses a value of the other numeric type itself; the rule says the same for int -> float
        assert result.successful == (problem is None), (name, value, result.reason, problem)
        got = ros.call(GetParameters, "/sim_node/get_parameters", GetParameters.Request(names=[name]), 20)
        now = parameter_value_to_python(got.values[0])
        if result.successful:
            assert now == value, (name, value, now)
        else:
            assert rules[name].problem(now) is None, (name, now)

    check()
    assert sim.proc.poll() is None, sim.output()
