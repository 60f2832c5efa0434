"""unitree_sim_node and unitree_bridge as processes on loopback DDS: the strict robot's rejections and counts,
the bridge's transitions through the strict robot (every command it sends accepted), its refusal to share
the LowCmd topic, and damping on Ctrl-C."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

pytestmark = pytest.mark.ros

SIM_READY = "unitree_sim_node ready"
BRIDGE_READY = "unitree_bridge ready"


def lowcmd_msg(mutate=None, mode_machine: int = 5, reseal: bool = True):
    """A LowCmd the robot accepts (body enabled, spawn-like gains), optionally mutated (then re-sealed)."""
    from unitree_hg.msg import LowCmd

    from fly_g1_sim.unitree import crc, messages
    from fly_g1_sim.unitree.safety import MotorTargets

    z = np.zeros(29)
    cmd = messages.build_lowcmd(MotorTargets(z, z, z, np.full(29, 40.0), np.full(29, 2.0)), mode_machine)
    if mutate is not None:
        mutate(cmd)
        if reseal:
            cmd.crc = crc.lowcmd_crc(cmd)
    msg = LowCmd()
    messages.fill_lowcmd(msg, cmd)
    return msg


def stats(client, node: str) -> dict:
    from std_srvs.srv import Trigger

    return json.loads(client.call(Trigger, f"/{node}/input_stats", Trigger.Request()).message)


def events_of(box) -> list[tuple[str, str, str]]:
    return [(e["from"], e["to"], e["reason"]) for e in (json.loads(m.data) for m in box.messages)]


def test_strict_sim_rejects_what_the_robot_would_and_counts_it(ros_env, procs, ros):
    from unitree_hg.msg import LowCmd

    procs.start_node("unitree_sim_node", ros_env, SIM_READY)
    pub = ros.publisher("/lowcmd", LowCmd)
    assert ros.wait_for_subscribers("/lowcmd", 1, 30)

    def bad_crc(c):
        c.crc ^= 0x10

    def nan(c):
        c.q[3] = np.nan

    def driven(c):
        c.mode[2] = 0

    def unknown_mode(c):
        c.mode[0] = 7

    sent = [
        lowcmd_msg(),
        lowcmd_msg(bad_crc, reseal=False),
        lowcmd_msg(mode_machine=4),
        lowcmd_msg(nan),
        lowcmd_msg(driven),
        lowcmd_msg(unknown_mode),
    ]
    for msg in sent:
        pub.publish(msg)
    pub.publish(b"\x00\x01\x00\x00" + bytes(40))  # serialized bytes too short for a LowCmd
    assert ros.wait_until(lambda: stats(ros, "unitree_sim_node")["/lowcmd"]["received"] >= 7, 20)
    s = stats(ros, "unitree_sim_node")
    assert s["/lowcmd"]["received"] == 7 and s["/lowcmd"]["rejected"] == 6, s
    for reason in ("malformed", "crc", "mode_machine", "nan", "disabled_driven", "mode"):
        assert s[f"/lowcmd:{reason}"]["rejected"] == 1, (reason, s)


def test_bridge_goes_wait_damping_ramp_policy_stale_and_the_strict_robot_accepts_every_command(
    ros_env, procs, ros
):
    """(state_timeout 2 s: on this shared 2-core machine the realtime sim can stall for 0.3 s.)"""
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from unitree_hg.msg import LowCmd

    from fly_g1_sim.unitree import crc, messages, strict
    from test_support.rosclient import latched_qos

    events = ros.collect("/fly_g1/bridge/events", String, latched_qos())
    cmds = ros.collect("/lowcmd", LowCmd, 50)
    procs.start_node("unitree_sim_node", ros_env, SIM_READY, hoist=True)  # damping hangs, not falls
    bridge = procs.start_node(
        "unitree_bridge", ros_env, BRIDGE_READY, ramp_time=0.5, peer_wait=0.5, state_timeout=2.0
    )
    assert ros.wait_until(lambda: any(e[1] == "damping" for e in events_of(events)), 30), bridge.output()
    assert ros.wait_until(lambda: len(cmds) > 5, 10)
    damping = messages.lowcmd_fields(cmds.last())
    assert strict.check_lowcmd(damping, 5) is None and damping.crc == crc.lowcmd_crc(damping)
    assert damping.mode.tolist() == [1] * 29 + [0] * 6 and damping.mode_pr == 0
    assert np.all(damping.kp == 0) and np.all(damping.kd[:29] > 0)

    res = ros.call(Trigger, "/unitree_bridge/start", Trigger.Request())
    assert res.success, res.message
    want = [("wait", "damping"), ("damping", "ramp"), ("ramp", "policy"), ("policy", "damping")]
    assert ros.wait_until(lambda: [e[:2] for e in events_of(events)] == want, 20), events_of(events)
    assert "stale policy" in events_of(events)[-1][2]
    s = stats(ros, "unitree_sim_node")
    assert s["/lowcmd"]["received"] > 100 and s["/lowcmd"]["rejected"] == 0, s


def test_bridge_refuses_to_start_beside_another_lowcmd_publisher(ros_env, procs, ros):
    """(peer_wait 8 s: discovery under this machine's load can take longer than the 2 s default; the bridge's
    periodic check catches a publisher found later.)"""
    from unitree_hg.msg import LowCmd

    ros.publisher("/lowcmd", LowCmd)
    bridge = procs.start(
        ["ros2", "run", "fly_g1_sim", "unitree_bridge", "--ros-args", "-p", "peer_wait:=8.0"], ros_env
    )
    assert bridge.proc.wait(timeout=60) == 1, bridge.output()
    assert "refusing to start" in bridge.output() and "other publisher" in bridge.output()


def test_ctrl_c_sends_damping_before_the_bridge_exits(ros_env, procs, ros):
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from unitree_hg.msg import LowCmd

    from test_support.rosclient import latched_qos

    events = ros.collect("/fly_g1/bridge/events", String, latched_qos())
    cmds = ros.collect("/lowcmd", LowCmd, 500)
    procs.start_node("unitree_sim_node", ros_env, SIM_READY, hoist=True)  # damping hangs, not falls
    bridge = procs.start_node(
        "unitree_bridge", ros_env, BRIDGE_READY, ramp_time=30.0, peer_wait=0.5, state_timeout=2.0
    )
    assert ros.wait_until(lambda: any(e[1] == "damping" for e in events_of(events)), 30), bridge.output()
    assert ros.call(Trigger, "/unitree_bridge/start", Trigger.Request()).success
    assert ros.wait_until(lambda: len(cmds) > 0 and cmds.last().motor_cmd[0].kp > 0, 10)  # ramping
    os.killpg(bridge.proc.pid, signal.SIGINT)
    assert bridge.proc.wait(timeout=20) == 0, bridge.output()
    assert ros.wait_until(lambda: events_of(events)[-1][:2] == ("ramp", "damping"), 5), events_of(events)
    assert events_of(events)[-1][2] == "Ctrl-C"
    assert cmds.last().motor_cmd[0].kp == 0.0 and cmds.last().motor_cmd[0].kd > 0  # the last command: damping


def test_the_bridge_and_the_strict_sim_bind_only_loopback(ros_env, procs, ros):
    from std_msgs.msg import String
    from test_loopback import _inet_sockets, _off_loopback

    from test_support.rosclient import latched_qos

    events = ros.collect("/fly_g1/bridge/events", String, latched_qos())
    started = {
        "unitree_sim_node": procs.start_node("unitree_sim_node", ros_env, SIM_READY, hoist=True),
        "unitree_bridge": procs.start_node("unitree_bridge", ros_env, BRIDGE_READY, peer_wait=0.5),
    }
    assert ros.wait_until(lambda: any(e[1] == "damping" for e in events_of(events)), 30)  # they talk
    sockets = {name: _inet_sockets(p.proc.pid) for name, p in started.items()}
    assert all(sockets.values()), sockets
    assert {name: _off_loopback(s) for name, s in sockets.items()} == {name: [] for name in started}


@pytest.mark.parametrize(
    ("exe", "param", "says"),
    [
        ("unitree_bridge", "ramp_time:=-1.0", "parameter ramp_time must be > 0"),
        ("unitree_bridge", "tilt_limit:=2.0", "parameter tilt_limit must be in (0, pi/2) rad"),
        ("unitree_sim_node", "mode_machine:=300", "parameter mode_machine must be in [0, 255]"),
        ("unitree_sim_node", "mode:=fast", "parameter mode must be 'realtime' or 'lockstep'"),
    ],
)
def test_a_bad_parameter_is_a_one_line_error(ros_env, procs, exe, param, says):
    node = procs.start(["ros2", "run", "fly_g1_sim", exe, "--ros-args", "-p", param], ros_env)
    assert node.proc.wait(timeout=60) == 1, node.output()
    assert f"{exe}: error: {says}" in node.output(), node.output()


def test_a_second_lowcmd_publisher_appearing_later_drops_to_damping(ros_env, procs, ros):
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from unitree_hg.msg import LowCmd

    from test_support.rosclient import latched_qos

    events = ros.collect("/fly_g1/bridge/events", String, latched_qos())
    procs.start_node("unitree_sim_node", ros_env, SIM_READY, hoist=True)
    bridge = procs.start_node(
        "unitree_bridge", ros_env, BRIDGE_READY, ramp_time=30.0, peer_wait=0.5, state_timeout=2.0
    )
    assert ros.wait_until(lambda: any(e[1] == "damping" for e in events_of(events)), 30), bridge.output()
    assert ros.call(Trigger, "/unitree_bridge/start", Trigger.Request()).success
    ros.publisher("/lowcmd", LowCmd)
    assert ros.wait_until(lambda: events_of(events)[-1][:2] == ("ramp", "damping"), 30), events_of(events)
    assert "another LowCmd publisher" in events_of(events)[-1][2]
