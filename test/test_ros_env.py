"""The tests' ROS environment check: a missing environment skips a ROS test locally and fails it in CI."""

from __future__ import annotations

import pytest

from test_support import rosenv


@pytest.fixture
def no_ros(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(rosenv, "ros_available", lambda: False)


def test_without_ros_a_ros_test_fails_under_ci(no_ros: None, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        rosenv.make_ros_env()


def test_without_ros_a_ros_test_skips_outside_ci(no_ros: None, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="ROS environment not set up"):
        rosenv.require_ros()
