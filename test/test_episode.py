"""Termination, success and E_v rules on synthetic data."""

import math

import numpy as np
import pytest

from fly_g1_sim.episode import (
    check_termination,
    episode_metrics,
    heading_frame_velocity,
    is_success,
    load_protocol,
    roll_pitch_yaw,
    velocity_rmse,
)

P = load_protocol()


def test_protocol_constants() -> None:
    assert P.speeds == (0.3, 0.5, 0.8) and P.yaw_offsets == (-0.05, 0.0, 0.05)
    assert P.policy_calls == 600 and P.duration_s == 12.0
    assert P.required_displacement(0.3) == pytest.approx(2.52)


def test_upright_does_not_terminate() -> None:
    assert check_termination(0.7, 0.2, -0.3, P) is None


def test_height_rule() -> None:
    assert check_termination(0.399, 0.0, 0.0, P) == "height"
    assert check_termination(0.4, 0.0, 0.0, P) is None


def test_orientation_rule() -> None:
    assert check_termination(0.7, 1.01, 0.0, P) == "orientation"
    assert check_termination(0.7, 0.0, -1.01, P) == "orientation"


def test_domain_rule_for_nonfinite_height() -> None:
    assert check_termination(math.nan, 0.0, 0.0, P) == "domain"
    assert check_termination(math.inf, 0.0, 0.0, P) == "domain"


def test_roll_pitch_yaw_of_yaw_quaternion() -> None:
    r, p, y = roll_pitch_yaw(np.array([math.cos(0.2), 0.0, 0.0, math.sin(0.2)]))
    assert (r, p) == pytest.approx((0.0, 0.0)) and y == pytest.approx(0.4)


def _metrics(dx: float, term: str | None, steps: int = 600, speed: float = 0.5):
    pos = np.zeros((steps + 1, 3))
    pos[:, 0] = np.linspace(0.0, dx, steps + 1)
    vel = np.tile([speed, 0.0], (steps, 1))
    return episode_metrics(pos, vel, term, None if term is None else steps * 0.02, steps, speed, P)


def test_success_rule() -> None:
    assert _metrics(4.2, None).success
    assert not _metrics(4.19, None).success
    assert not _metrics(6.0, "height", steps=300).success
    assert not _metrics(6.0, None, steps=599).success


def test_velocity_rmse_synthetic() -> None:
    v = np.array([[0.5, 0.0], [0.3, 0.1], [0.6, -0.2]])
    expected = math.sqrt(((0.0) + (0.04 + 0.01) + (0.01 + 0.04)) / 3)
    assert velocity_rmse(v, 0.5) == pytest.approx(expected)
    assert math.isnan(velocity_rmse(np.zeros((0, 2)), 0.5))


def test_velocity_rmse_excludes_terminal_state() -> None:
    pos = np.zeros((4, 3))
    vel = np.array([[0.5, 0.0], [0.5, 0.0], [9.0, 9.0]])
    m = episode_metrics(pos, vel, "height", 0.06, 3, 0.5, P)
    assert m.velocity_rmse == 0.0 and m.terminated and m.termination_type == "height"


def test_heading_frame_velocity() -> None:
    v = heading_frame_velocity(np.array([[0.0, 1.0, 0.3]]), np.array([math.pi / 2]))
    np.testing.assert_allclose(v, [[1.0, 0.0]], atol=1e-15)


@pytest.mark.parametrize(
    "terminated, calls, dx, expected",
    [(False, 600, 4.2, True), (True, 600, 4.2, False), (False, 599, 4.2, False), (False, 600, 4.19, False)],
    ids=["success", "terminated", "short", "too-little-progress"],
)
def test_success_rule_needs_every_condition(terminated: bool, calls: int, dx: float, expected: bool) -> None:
    assert is_success(terminated, calls, P.policy_calls, dx, P.required_displacement(0.5)) is expected
