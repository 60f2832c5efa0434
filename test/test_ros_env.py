"""The tests' dependency checks: a missing ROS environment, OpenGL, Chromium, Ray or Xvfb skips a test locally
and fails it in CI."""

from __future__ import annotations

import pytest

from test_support import requires, rosenv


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


def _missing_gl(monkeypatch: pytest.MonkeyPatch) -> None:
    from fly_g1_study import render

    def no_gl(backends=None):
        raise render.RenderUnavailableError("no headless OpenGL back end works here (test)")

    monkeypatch.setattr(render, "ensure_gl", no_gl)


def _missing_browser(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(requires.shutil, "which", lambda name: None)


def _missing_ray(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError


def _missing_xvfb(monkeypatch: pytest.MonkeyPatch) -> None:
    from test_support import xvfb

    def no_xvfb(*args, **kwargs):
        raise RuntimeError("Xvfb is not installed (test)")

    monkeypatch.setattr(xvfb, "start_xvfb", no_xvfb)


CHECKS = {
    "gl (figures, atlas, render)": (_missing_gl, requires.require_gl),
    "chromium (report)": (_missing_browser, requires.require_browser),
    "ray (sweep, executors)": (_missing_ray, lambda: requires.require_module("ray")),
    "xvfb (viewer)": (_missing_xvfb, lambda: requires.require_xvfb(None, None, None)),
}


@pytest.mark.parametrize("check", list(CHECKS))
@pytest.mark.parametrize("ci", ["", "true"])
def test_a_missing_test_dependency_skips_locally_and_fails_under_ci(
    monkeypatch: pytest.MonkeyPatch, check: str, ci: str
) -> None:
    missing, require = CHECKS[check]
    missing(monkeypatch)
    monkeypatch.setenv("CI", ci)
    expected = pytest.fail.Exception if ci else pytest.skip.Exception
    with pytest.raises(expected):
        require()
