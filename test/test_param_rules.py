"""Node parameter rules (fly_g1_sim.param_rules, fly_g1_policy.node_params) without DDS: the values the
nodes accept at start-up and while running."""

from __future__ import annotations

import math

import pytest

from fly_g1_policy.node_params import policy_rules
from fly_g1_sim.input_ranges import input_ranges
from fly_g1_sim.node_config import node_defaults
from fly_g1_sim.param_rules import change_problem, sim_rules, start_problems

SIM = sim_rules(node_defaults("sim", "sim_node"))
POLICY = policy_rules(node_defaults("policy", "policy_node"))


@pytest.mark.parametrize(
    ("name", "value", "needle"),
    [
        ("mode", "banana", "mode = 'banana' is not one of: realtime, lockstep"),
        ("speed", math.nan, "speed = nan m/s outside [-2, 2] m/s"),
        ("speed", 100.0, "speed = 100 m/s outside [-2, 2] m/s"),
        ("speed", 100, "speed must be a floating-point number (e.g. 100.0), got the integer 100"),
        ("max_steps", -5, "max_steps = -5 outside [0, 1000000000]"),
        ("terrain", "mars", "terrain = 'mars' is not one of: flat,"),
        ("friction_scale", 0.0, "friction_scale = 0 outside (0, 10]"),
        ("lockstep_timeout", math.inf, "lockstep_timeout = inf s outside"),
        ("exit_when_done", 1, "exit_when_done must be a boolean, got 1"),
    ],
)
def test_bad_sim_node_values_are_refused_at_start_up_with_the_reason(name, value, needle) -> None:
    (problem,) = start_problems(SIM, {name: value})
    assert needle in problem


def test_the_defaults_are_accepted() -> None:
    assert start_problems(SIM, node_defaults("sim", "sim_node")) == []
    assert start_problems(POLICY, node_defaults("policy", "policy_node")) == []


@pytest.mark.parametrize(
    "name", ["mode", "terrain", "speed", "yaw_offset", "seed", "targets_depth", "payload_mass"]
)
def test_what_is_read_at_start_up_cannot_change_while_running(name) -> None:
    value = node_defaults("sim", "sim_node")[name]
    assert "read-only" in change_problem(SIM, name, value)


def test_a_good_runtime_change_is_allowed_and_a_bad_one_refused() -> None:
    assert change_problem(SIM, "max_steps", 600) is None
    assert change_problem(SIM, "max_steps", -5) == "max_steps = -5 outside [0, 1000000000]"
    assert "nan" in change_problem(SIM, "lockstep_timeout", math.nan)


def test_a_parameter_without_a_rule_is_left_to_rclpy() -> None:
    assert change_problem(SIM, "use_sim_time", True) is None


def test_speed_and_command_take_the_declared_input_ranges() -> None:
    ranges = input_ranges()
    assert SIM["speed"].range == ranges.reset_speed and SIM["yaw_offset"].range == ranges.reset_yaw_offset
    assert POLICY["command_vx"].range == ranges.cmd_linear_x
    assert POLICY["command_yaw_rate"].range == ranges.cmd_angular_z


def test_every_numeric_parameter_has_a_range() -> None:
    for rules in (SIM, POLICY):
        for rule in rules.values():
            if rule.kind in (int, float):
                assert rule.range is not None, rule.name


def test_policy_node_values() -> None:
    assert "is not one of: t_graph" in start_problems(POLICY, {"controller": "banana"})[0]
    assert change_problem(POLICY, "command_vx", 5.0) == "command_vx = 5 m/s outside [-2, 2] m/s"
    assert change_problem(POLICY, "motor_state_reset", True) is None
    assert "read-only" in change_problem(POLICY, "checkpoint", "x.onnx")


def test_the_log_throttle_is_read_only_on_both_nodes() -> None:
    """rclpy fixes a throttled log call's period at its first call; a live change killed the node."""
    assert SIM["error_throttle"].read_only and POLICY["error_throttle"].read_only
