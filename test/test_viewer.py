"""MuJoCo's viewer on the live simulation: a real window under Xvfb shows the robot (sim_node -p viewer:=true,
fly-g1 episode --viewer); without a display the node says so and runs on. The window tests are skipped,
with the reason, where Xvfb cannot start, and fail there under CI=true."""

from __future__ import annotations

import time

import numpy as np
import pytest

from fly_g1_sim.terrain import make_terrain
from fly_g1_sim.viewer import ViewerSlot, open_viewer


@pytest.fixture
def xdisplay(procs, tmp_path, ros_env):
    from test_support.requires import require_xvfb

    return require_xvfb(procs, tmp_path / "fb", ros_env)  # skipped without Xvfb, failed under CI=true


def _wait_for_robot(display, timeout: float) -> tuple[bool, str, np.ndarray]:
    from test_support.xvfb import robot_in_centre

    end = time.monotonic() + timeout
    while True:
        img = display.screenshot()
        ok, why = robot_in_centre(img)
        if ok or time.monotonic() >= end:
            return ok, why, img
        time.sleep(0.1)


def test_open_viewer_without_display_says_why(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    viewer, message = open_viewer(make_terrain("flat"))
    assert viewer is None
    assert "no display" in message


def test_viewer_slot_reports_a_refused_window_once():
    def refuse(*_a, **_k):
        raise RuntimeError("GLFW could not open a window")

    logs: list[str] = []
    slot = ViewerSlot(logs.append, launch=refuse)
    slot.use_terrain(make_terrain("flat"))
    slot.use_terrain(make_terrain("upstairs"))
    slot.show(np.zeros(36), 0.0)  # no window: nothing to do, no error
    assert len(logs) == 1 and "could not open a window" in logs[0]


@pytest.mark.ros
def test_sim_node_viewer_shows_the_robot_under_xvfb(procs, ros_env, xdisplay, tmp_path):
    env = dict(ros_env, DISPLAY=xdisplay.display)
    sim = procs.start_node(
        "sim_node", env, "sim_node ready", mode="realtime", hold_for_policy=False, viewer=True, timeout=60
    )
    assert sim.wait_for_output("viewer on", 30), sim.output()
    ok, why, img = _wait_for_robot(xdisplay, timeout=30)
    if not ok:
        import imageio

        imageio.imwrite(tmp_path / "screen.png", img)
    assert ok, f"{why}; screenshot {tmp_path / 'screen.png'}; {sim.output()[-2000:]}"
    assert sim.proc.poll() is None, sim.output()


@pytest.mark.ros
def test_sim_node_without_display_logs_and_runs_on(procs, ros_env):
    from sensor_msgs.msg import JointState

    from test_support.rosclient import RosClient

    env = {k: v for k, v in ros_env.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    sim = procs.start_node(
        "sim_node", env, "sim_node ready", mode="realtime", hold_for_policy=False, viewer=True, timeout=60
    )
    assert sim.wait_for_output("viewer off: no display", 10), sim.output()
    with RosClient(env) as ros:
        states = ros.collect("/joint_states", JointState)
        assert ros.wait_until(lambda: len(states) >= 25, timeout=30), sim.output()


def test_episode_viewer_runs_the_episode_in_a_window(procs, ros_env, xdisplay):
    env = dict(ros_env, DISPLAY=xdisplay.display)
    run = procs.start(["fly-g1", "episode", "--viewer", "--controller", "hold", "--json"], env)
    assert run.wait_for_output("viewer on", 60), run.output()
    ok, why, _ = _wait_for_robot(xdisplay, timeout=30)
    assert ok, why
    run.proc.wait(timeout=60)
    assert run.proc.returncode in (0, 3), run.output()  # 3: a condition that is not a success
    assert '"controller": "hold"' in run.output()
