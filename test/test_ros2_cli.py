"""The project's `ros2` command: syntax errors and live verbs against running nodes (loopback only)."""

from __future__ import annotations

import subprocess
import time

import pytest

pytestmark = pytest.mark.ros


def ros2(env, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], env=env, capture_output=True, text=True, timeout=timeout)


def assert_one_line_error(result: subprocess.CompletedProcess, *needles: str) -> None:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_unknown_verb_names_the_real_ros2cli(ros_env):
    result = ros2(ros_env, "doctor")
    assert_one_line_error(result, "unknown verb 'doctor'", "ros2cli")


def test_run_unknown_package_is_one_line_error(ros_env):
    assert_one_line_error(ros2(ros_env, "run", "no_such_pkg", "x"), "package 'no_such_pkg' not found")


def test_run_unknown_executable_lists_available(ros_env):
    assert_one_line_error(ros2(ros_env, "run", "fly_g1_sim", "nope"), "no executable 'nope'", "sim_node")


@pytest.mark.parametrize(
    "exe",
    [
        "sim_node", "policy_node", "intervention_node", "recorder_node", "replay_node", "unitree_bridge",
        "unitree_sim_node",
    ],
)  # fmt: skip
def test_run_node_help_prints_usage_and_parameters(ros_env, exe):
    result = ros2(ros_env, "run", "fly_g1_sim", exe, "--help")
    assert result.returncode == 0, result.stderr
    assert f"usage: ros2 run fly_g1_sim {exe}" in result.stdout
    assert "parameters (defaults from" in result.stdout


def test_service_call_malformed_yaml(ros_env):
    result = ros2(ros_env, "service", "call", "/x", "std_srvs/srv/SetBool", "{data: [}")
    assert_one_line_error(result, "malformed YAML")


def test_service_call_unknown_type(ros_env):
    assert_one_line_error(
        ros2(ros_env, "service", "call", "/x", "std_srvs/srv/Nope", "{}"), "unknown type 'std_srvs/srv/Nope'"
    )


def test_service_call_unknown_field(ros_env):
    assert_one_line_error(
        ros2(ros_env, "service", "call", "/x", "std_srvs/srv/SetBool", "{dat: true}"), "unknown field 'dat'"
    )


def test_service_call_missing_service_times_out_cleanly(ros_env):
    result = ros2(ros_env, "service", "call", "/nobody_here", "std_srvs/srv/Trigger", "--timeout", "2")
    assert_one_line_error(result, "service '/nobody_here' not available")


def test_live_node_service_and_node_lists(ros_env, procs):
    procs.start(["ros2", "run", "fly_g1_sim", "intervention_node"], ros_env)
    deadline = time.monotonic() + 20
    while True:
        listed = ros2(ros_env, "service", "list", "-t")
        if "/intervention_node/get_parameters" in listed.stdout or time.monotonic() > deadline:
            break
    assert "/intervention_node/get_parameters [rcl_interfaces/srv/GetParameters]" in listed.stdout
    assert "/intervention_node" in ros2(ros_env, "node", "list").stdout
    call = ros2(
        ros_env,
        "service",
        "call",
        "/intervention_node/get_parameters",
        "rcl_interfaces/srv/GetParameters",
        "{names: [publish_events]}",
    )
    assert call.returncode == 0, call.stderr
    assert "response:" in call.stdout and "bool_value=True" in call.stdout


def test_topic_pub_echo_once(ros_env, procs):
    procs.start(
        [
            "ros2",
            "topic",
            "pub",
            "-r",
            "10",
            "/fly_g1_test_cmd",
            "geometry_msgs/msg/Twist",
            "{linear: {x: 0.5}}",
        ],
        ros_env,
    )
    result = ros2(ros_env, "topic", "echo", "/fly_g1_test_cmd", "--once", "--timeout", "20")
    assert result.returncode == 0, result.stderr
    assert "linear:\n  x: 0.5" in result.stdout and result.stdout.rstrip().endswith("---")


def test_topic_hz_measures_publisher_rate(ros_env, procs):
    procs.start(
        ["ros2", "topic", "pub", "-r", "20", "/fly_g1_test_rate", "std_msgs/msg/String", "{data: tick}"],
        ros_env,
    )
    hz = procs.start(["ros2", "topic", "hz", "/fly_g1_test_rate", "--window", "40"], ros_env)
    assert hz.wait_for_output("average rate", timeout=25), hz.output()

    def reports() -> int:
        return sum(line.startswith("average rate") for line in hz.output().splitlines())

    end = time.monotonic() + 30
    while reports() < 4 and time.monotonic() < end:  # one report per second; the later ones span 40 msgs
        time.sleep(0.1)
    assert reports() >= 4, hz.output()
    rates = [
        float(line.split(":")[1]) for line in hz.output().splitlines() if line.startswith("average rate")
    ]
    assert 15.0 < rates[-1] < 25.0, hz.output()


def test_topic_list_shows_types(ros_env, procs):
    procs.start(
        ["ros2", "topic", "pub", "-r", "5", "/fly_g1_test_list", "std_msgs/msg/String", "{}"], ros_env
    )
    deadline = time.monotonic() + 20
    while True:
        listed = ros2(ros_env, "topic", "list", "-t").stdout
        if "/fly_g1_test_list" in listed or time.monotonic() > deadline:
            break
    assert "/fly_g1_test_list [std_msgs/msg/String]" in listed


def test_bag_info_on_a_missing_bag_is_one_clear_line(ros_env, tmp_path):
    result = ros2(ros_env, "bag", "info", str(tmp_path / "none"))
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    assert f"bag '{tmp_path / 'none'}' does not exist" in result.stderr


@pytest.mark.parametrize(("sig", "status"), [("SIGTERM", 143), ("SIGINT", 130)])
def test_topic_echo_once_stopped_by_a_signal_exits_quietly(ros_env, procs, sig, status):
    import signal

    echo = procs.start(
        ["ros2", "topic", "echo", "--once", "/fly_g1_test_silent", "std_msgs/msg/String"], ros_env
    )
    time.sleep(5.0)  # past start-up and the wait for publishers: spinning for a message
    assert echo.proc.poll() is None, echo.output()
    echo.proc.send_signal(getattr(signal, sig))
    assert echo.proc.wait(timeout=20) == status, echo.output()
    assert "Traceback" not in echo.output() and "Exception" not in echo.output(), echo.output()
