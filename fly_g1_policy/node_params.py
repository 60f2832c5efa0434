"""policy_node's parameter rules (no ROS): :class:`fly_g1_sim.param_rules.ParamRule` per parameter.

The command takes config/robot.yaml ``input_ranges.cmd_vel`` (the range of /cmd_vel), the substitution
depth ``input_ranges.parameters``; controller, checkpoint and substitution depth are read at start-up
(read-only), the others apply at once when changed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from fly_g1_policy.controllers import CONTROLLERS
from fly_g1_sim.input_ranges import InputRanges, input_ranges
from fly_g1_sim.param_rules import ParamRule, parameter_range

READ_ONLY_POLICY = frozenset(
    {"controller", "checkpoint", "substitution_depth", "publisher_check_period", "error_throttle"}
)
"""policy_node parameters read at start-up only (the controller and its substitutions are built once;
rclpy fixes a throttled log call's period at its first call)."""


def policy_rules(defaults: Mapping[str, Any], ranges: InputRanges | None = None) -> dict[str, ParamRule]:
    """The rule of every policy_node parameter in ``defaults`` (config/policy.yaml ``ros__parameters``)."""
    ranges = ranges or input_ranges()
    command = {
        "command_vx": ranges.cmd_linear_x,
        "command_vy": ranges.cmd_linear_y,
        "command_yaw_rate": ranges.cmd_angular_z,
    }
    rules = {}
    for name, default in defaults.items():
        kind = type(default)
        rng, choices = None, ()
        if name == "controller":
            choices = tuple(CONTROLLERS)
        elif name in command:
            rng = command[name]
        elif name in ("error_throttle", "publisher_check_period"):
            rng = parameter_range(ranges, name, "s")
        elif kind in (int, float):
            rng = parameter_range(ranges, name)
        rules[name] = ParamRule(name, kind, range=rng, choices=choices, read_only=name in READ_ONLY_POLICY)
    return rules
