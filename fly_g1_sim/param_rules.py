"""What a node parameter accepts, and whether it may change while the node runs (no ROS imports).

A :class:`ParamRule` holds a parameter's type, its accepted values (a :class:`~fly_g1_sim.input_ranges.Range`
or a list of choices) and ``read_only`` (read once at start-up: changing it while the node runs is
refused). Numeric ranges come from ``config/robot.yaml`` ``input_ranges`` (the speed and yaw offset of
``reset``, the command of ``cmd_vel``, and ``parameters`` for the rest) and, for the perturbation
parameters, from :data:`fly_g1_sim.perturbation.RANGES`. The same checks serve start-up values
(:func:`start_problems`: ``-p name:=value`` and parameter files) and run-time changes
(:func:`change_problem`: ``ros2 param set``, the standard ``~/set_parameters`` services). sim_node's
rules: :func:`sim_rules`; policy_node's: :func:`fly_g1_policy.node_params.policy_rules`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from fly_g1_sim import perturbation
from fly_g1_sim.input_ranges import InputRanges, Range, input_ranges, short
from fly_g1_sim.terrain import terrain_names

TYPE_NAMES = {bool: "a boolean", int: "an integer", float: "a floating-point number", str: "a string"}


@dataclass(frozen=True)
class ParamRule:
    """One parameter: ``kind`` (bool, int, float or str), accepted ``range`` (numbers, inclusive) or
    ``choices`` (strings), ``low_open`` (the range's low end excluded) and ``read_only``."""

    name: str
    kind: type
    description: str = ""
    range: Range | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    low_open: bool = False

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is refused (type, range, choices); None when it is accepted."""
        if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
            return f"{self.name} must be {TYPE_NAMES[float]} (e.g. {value}.0), got the integer {value}"
        if isinstance(value, bool) != (self.kind is bool) or not isinstance(value, self.kind):
            return f"{self.name} must be {TYPE_NAMES[self.kind]}, got {value!r}"
        if self.choices and value not in self.choices:
            return f"{self.name} = '{value}' is not one of: {', '.join(self.choices)}"
        if self.range is not None:
            rng = self.range
            if self.kind is int and not rng.low <= value <= rng.high:
                return f"{self.name} = {value} outside [{int(rng.low)}, {int(rng.high)}]"
            if self.kind is float:
                v = float(value)
                if not rng.contains(v) or (self.low_open and v == rng.low):
                    if self.low_open and math.isfinite(v):
                        unit = f" {rng.unit}" if rng.unit else ""
                        return f"{self.name} = {short(v)}{unit} outside ({short(rng.low)}, {short(rng.high)}]"
                    return rng.problem(self.name, v)
        return None


def change_problem(rules: Mapping[str, ParamRule], name: str, value: Any) -> str | None:
    """Why setting parameter ``name`` to ``value`` while the node runs is refused; None when allowed.
    A parameter without a rule (rclpy's own, e.g. use_sim_time) is left to rclpy."""
    rule = rules.get(name)
    if rule is None:
        return None
    if rule.read_only:
        return f"{name} is read-only: it is read at start-up (restart the node with -p {name}:=...)"
    return rule.problem(value)


def start_problems(rules: Mapping[str, ParamRule], values: Mapping[str, Any]) -> list[str]:
    """Why the start-up values (name -> value) are refused, one text per bad parameter (empty: all good)."""
    return [p for name, value in values.items() if name in rules and (p := rules[name].problem(value))]


def parameter_range(ranges: InputRanges, name: str, unit: str = "") -> Range:
    """``input_ranges.parameters.<name>`` with ``unit``; KeyError naming it when robot.yaml lacks it."""
    try:
        rng = ranges.parameters[name]
    except KeyError:
        raise KeyError(f"config/robot.yaml input_ranges.parameters has no range for '{name}'") from None
    return Range(rng.low, rng.high, unit)


READ_ONLY_SIM = frozenset(
    {"mode", "terrain", "speed", "yaw_offset", "seed", "start_paused", "targets_depth", "publish_tf"}
    | {"service_depth", "publisher_check_period", "error_throttle"}
    | {"viewer", *perturbation.FIELDS}
)
"""sim_node parameters read at start-up only (the condition changes by ~/reset; the perturbation, QoS,
visualisation and mode are built once; rclpy fixes a throttled log call's period at its first call)."""

SIM_UNITS = {
    "wait_for_policy": "s", "lockstep_timeout": "s", "stats_period": "s", "error_throttle": "s",
    "resend_period": "s", "policy_wait_warn": "s", "publisher_check_period": "s",
}  # fmt: skip


def sim_rules(defaults: Mapping[str, Any], ranges: InputRanges | None = None) -> dict[str, ParamRule]:
    """The rule of every sim_node parameter in ``defaults`` (config/sim.yaml ``ros__parameters``);
    its kind is the default's."""
    ranges = ranges or input_ranges()
    pert = {name: (low, high, low_open) for name, low, high, low_open in perturbation.RANGES}
    rules = {}
    for name, default in defaults.items():
        kind = type(default)
        rng, choices, low_open = None, (), False
        if name == "mode":
            choices = ("realtime", "lockstep")
        elif name == "terrain":
            choices = tuple(terrain_names())
        elif name == "speed":
            rng = ranges.reset_speed
        elif name == "yaw_offset":
            rng = ranges.reset_yaw_offset
        elif name in pert:
            low, high, low_open = pert[name]
            rng = Range(float(low), float(high))
        elif kind in (int, float):
            rng = parameter_range(ranges, name, SIM_UNITS.get(name, ""))
        rules[name] = ParamRule(
            name, kind, range=rng, choices=choices, read_only=name in READ_ONLY_SIM, low_open=low_open
        )
    return rules
