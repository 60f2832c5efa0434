"""Input ranges and checks without DDS: config/robot.yaml input_ranges, the range checks, message checks in
fly_g1_sim.bridge, the counters, and the typed YAML conversion of the `ros2` verbs (fly_g1_sim.rosmsg)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fly_g1_sim.input_ranges import (
    InputCounters,
    MessageError,
    Range,
    check,
    check_command,
    check_int,
    check_substitute_calls,
    input_ranges,
)
from test_support.rosenv import require_ros

R = input_ranges()


@pytest.mark.parametrize("value", [100.0, 1e300, -3.0, math.nan, math.inf])
def test_command_out_of_range_names_field_value_and_range(value: float) -> None:
    with pytest.raises(MessageError) as err:
        check_command(value, 0.0, 0.0, R)
    assert str(err.value) == f"linear.x = {value:.3g} m/s outside [-2, 2] m/s"


def test_command_in_range_is_returned() -> None:
    np.testing.assert_array_equal(check_command(0.5, -0.2, 1.0, R), [0.5, -0.2, 1.0])


def test_step_count_bound_comes_from_config() -> None:
    assert check_int("steps", 1500, R.step_steps) == 1500
    with pytest.raises(MessageError, match=r"steps = 1000000000 outside \[0, 1500\]"):
        check_int("steps", 1_000_000_000, R.step_steps)


@pytest.mark.parametrize("calls", [0, -2, 30001, 4294967295])
def test_substitute_calls_outside_range_rejected(calls: int) -> None:
    with pytest.raises(MessageError, match=rf"calls = {calls} outside \[1, 30000\]"):
        check_substitute_calls(calls, R)


def test_substitute_until_cleared_accepted() -> None:
    assert check_substitute_calls(-1, R) == -1


def test_range_rejects_reversed_bounds() -> None:
    from fly_g1_sim.config import ConfigError

    with pytest.raises(ConfigError):
        Range(1.0, 0.0)


def test_check_prints_numbers_short() -> None:
    with pytest.raises(MessageError) as err:
        check("kp[x]", 1.7e308, Range(1.0, 1000.0, "N m/rad"))
    assert str(err.value) == "kp[x] = 1.7e+308 N m/rad outside [1, 1e+03] N m/rad"


# ------------------------------------------------------------------------------------------- messages
def _targets(kp=None, kd=None):
    from fly_g1_msgs.msg import JointTargets

    from fly_g1_sim.joints import SDK_JOINT_NAMES
    from test_support.rosclient import hold_targets

    msg = JointTargets(name=list(SDK_JOINT_NAMES), position=hold_targets().tolist())
    msg.kp = [] if kp is None else kp
    msg.kd = [] if kd is None else kd
    return msg


def _limits():
    from fly_g1_sim.bridge import TargetLimits

    return TargetLimits(low=np.full(29, -10.0), high=np.full(29, 10.0), ranges=R)


@pytest.mark.parametrize(("label", "value"), [("kp", 1e12), ("kp", 1.7e308), ("kp", 0.0), ("kd", 0.0)])
def test_gain_out_of_range_rejected(label: str, value: float) -> None:
    require_ros()
    from fly_g1_sim.bridge import targets_from_msg

    gains = {"kp": [50.0] * 29, "kd": [2.0] * 29}
    gains[label] = [value] * 29
    with pytest.raises(MessageError) as err:
        targets_from_msg(_targets(**gains), _limits())
    assert str(err.value).startswith(f"{label}[left_hip_pitch_joint] = {value:.3g} N m"), err.value


def test_gains_in_range_accepted() -> None:
    require_ros()
    from fly_g1_sim.bridge import targets_from_msg

    _, kp, kd = targets_from_msg(_targets([50.0] * 29, [2.0] * 29), _limits())
    assert kp is not None and kd is not None and np.all(kp == 50.0) and np.all(kd == 2.0)


@pytest.mark.parametrize(
    ("spoil", "needle"),
    [
        (
            lambda js, imu: setattr(js, "position", [1e300, *js.position[1:]]),
            "position[left_hip_pitch_joint] = 1e+300 rad",
        ),
        (
            lambda js, imu: setattr(js, "velocity", [*js.velocity[:28], -5e3]),
            "velocity[right_wrist_yaw_joint] = -5e+03",
        ),
        (lambda js, imu: setattr(imu.angular_velocity, "z", 1e300), "angular_velocity[z] = 1e+300 rad/s"),
        (lambda js, imu: setattr(imu.orientation, "w", 2.0), "imu orientation is not a unit quaternion"),
    ],
)
def test_observation_out_of_range_rejected(spoil, needle: str) -> None:
    require_ros()
    from fly_g1_sim.bridge import reading_from_msgs
    from test_support.rosenv import observation

    js, imu = observation(0.02)
    spoil(js, imu)
    with pytest.raises(MessageError) as err:
        reading_from_msgs(js, imu, R)
    assert needle in str(err.value)


def test_counters_count_received_rejected_and_lost() -> None:
    c = InputCounters()
    c.declare("a")
    for _ in range(3):
        c.received("a")
    assert c.rejected("a") == 1
    c.lost("a", 7)
    assert c.get("a") == (3, 1, 7)
    assert '"a": {"lost": 7, "received": 3, "rejected": 1}' in c.to_json()


# ------------------------------------------------------------------------------------------- verbs' YAML
def _set(cls_path: str, values: dict):
    require_ros()
    from fly_g1_sim.rosmsg import resolve_type, set_fields

    cls = resolve_type(cls_path, kind="srv")
    return set_fields(cls.Request(), values)


@pytest.mark.parametrize(
    ("srv", "values", "needle"),
    [
        ("std_srvs/srv/SetBool", {"data": 1}, "field 'data' (boolean) expects true or false, got 1 (int)"),
        ("std_srvs/srv/SetBool", {"data": "notabool"}, "expects true or false, got 'notabool'"),
        ("fly_g1_msgs/srv/Reset", {"terrain": 5}, "field 'terrain' (string) expects a string, got 5 (int)"),
        ("fly_g1_msgs/srv/Reset", {"seed": -1}, "field 'seed' (uint32) = -1 outside [0, 4294967295]"),
        ("fly_g1_msgs/srv/Reset", {"speed": "fast"}, "field 'speed' (double) expects a number"),
        ("fly_g1_msgs/srv/Reset", {"speed": True}, "field 'speed' (double) expects a number"),
        ("fly_g1_msgs/srv/Substitute", {"calls": 1.5}, "field 'calls' (int32) expects an integer, got 1.5"),
        ("fly_g1_msgs/srv/Substitute", {"calls": 4294967295}, "(int32) = 4294967295 outside [-2147483648, "),
        ("fly_g1_msgs/srv/StepSimulation", {"steps": 2**32}, "(uint32) = 4294967296 outside [0, 4294967295]"),
    ],
)
def test_yaml_value_of_wrong_type_is_an_interface_error(srv: str, values: dict, needle: str) -> None:
    require_ros()
    from fly_g1_sim.rosmsg import InterfaceError

    with pytest.raises(InterfaceError) as err:
        _set(srv, values)
    assert needle in str(err.value)


def test_float_field_takes_ints_and_float_strings() -> None:
    req = _set("fly_g1_msgs/srv/Reset", {"speed": "1.0e9", "yaw_offset": 1})
    assert req.speed == 1e9 and req.yaw_offset == 1.0


def test_fixed_array_length_checked() -> None:
    require_ros()
    from sensor_msgs.msg import Imu

    from fly_g1_sim.rosmsg import InterfaceError, set_fields

    with pytest.raises(InterfaceError, match="expects exactly 9 values, got 8"):
        set_fields(Imu(), {"orientation_covariance": [0.0] * 8})
