"""The same condition through policy_node -> unitree_bridge -> unitree_sim_node (lockstep) against the native
graph: the difference is explained exactly and bounded.

Through Unitree's interface the policy sees LowState's float32 values and the robot gets LowCmd's float32
targets and gains, clamped by the bridge to the joint limits. :class:`fly_g1_sim.unitree.wire.WireSimulator`
applies exactly these to the shared simulator, so:

1. the bridged graph's episode is bit-identical to ``run_episode`` on the WireSimulator (ROS, below);
2. the float32 rounding alone moves the joints by less than ``ROUNDING_Q`` rad and the base by less than
   ``ROUNDING_POS`` m on flat ground over the whole episode, and upstairs until the fall (headless, below);
3. the clamp is the rest: the trajectory leaves the unclamped one at the state after the first call whose
   targets exceed a joint limit (T_graph asks for ankle-roll targets beyond the limits from call 3 on, so
   the clamp changes every episode; it is a safety feature of the bridge, not of the native graph).

The graph runs with the bridge's two other drops to damping out of the way (tilt_limit above the protocol's
termination tilt, target_fault_margin wide): on the stairs T_graph's targets pass the joint limits by more
than the default 0.5 rad a few calls before it falls, and the bridge would damp it there (the safety tests
check those drops).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from fly_g1_policy.controllers import make_controller
from fly_g1_sim.runner import run_episode
from fly_g1_sim.terrain import make_terrain
from fly_g1_sim.unitree.limits import joint_limits
from fly_g1_sim.unitree.wire import WireSimulator, f32

SHORT = 100
ROUNDING_Q = 1e-5
"""[rad] bound of the float32 rounding's effect on the joints (measured: 8.5e-6 flat over 600 calls)."""
ROUNDING_POS = 1e-4
"""[m] bound of its effect on the base position (measured: 1.7e-5 flat over 600 calls)."""


def episode(terrain: str, calls: int | None = None, wire: bool = False, clamp: bool = True):
    sim = WireSimulator(make_terrain(terrain), clamp=clamp) if wire else None
    return run_episode(make_controller("t_graph"), terrain, 0.5, 0.0, simulator=sim, max_calls=calls)


@pytest.mark.slow
def test_float32_rounding_alone_is_bounded_on_flat_ground():
    native, rounded = episode("flat"), episode("flat", wire=True, clamp=False)
    assert native.steps == rounded.steps == 600
    assert np.abs(native.q - rounded.q).max() < ROUNDING_Q
    assert np.abs(native.base_pos - rounded.base_pos).max() < ROUNDING_POS
    assert native.metrics.success == rounded.metrics.success
    assert not np.array_equal(native.q, rounded.q)  # the rounding is there


@pytest.mark.slow
def test_float32_rounding_alone_upstairs_keeps_the_ending_and_is_bounded_for_100_calls():
    native, rounded = episode("upstairs"), episode("upstairs", wire=True, clamp=False)
    assert (native.steps, native.metrics.termination_type) == (
        rounded.steps,
        rounded.metrics.termination_type,
    )
    assert np.abs(native.q[:101] - rounded.q[:101]).max() < ROUNDING_Q
    assert np.abs(native.base_pos[:101] - rounded.base_pos[:101]).max() < ROUNDING_POS


def test_the_clamp_changes_the_trajectory_from_the_first_clamped_call_on():
    low, high = joint_limits()
    rounded, clamped = episode("flat", 20, wire=True, clamp=False), episode("flat", 20, wire=True)
    first = int(np.flatnonzero(((rounded.targets < low) | (rounded.targets > high)).any(axis=1))[0])
    assert np.array_equal(rounded.q[: first + 1], clamped.q[: first + 1])
    assert not np.array_equal(rounded.q[first + 1], clamped.q[first + 1])
    np.testing.assert_array_equal(clamped.targets[first], rounded.targets[first])  # the policy asked the same


@pytest.mark.ros
@pytest.mark.parametrize(
    ("terrain", "calls"),
    [
        ("flat", SHORT),
        pytest.param("flat", None, marks=pytest.mark.slow, id="flat-full"),
        pytest.param("upstairs", None, marks=pytest.mark.slow, id="upstairs-full"),
    ],
)
def test_bridged_lockstep_graph_matches_the_wire_model_exactly(ros_env, procs, terrain, calls):
    """Base pose (float64 ground truth on /fly_g1/odom) and joint positions (/joint_states: LowState's
    float32 of the state) of every step, the step count and the ending."""
    from fly_g1_msgs.msg import EpisodeEvent
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    from fly_g1_sim.episode import load_protocol
    from test_support.rosclient import RosClient, latched_qos, stamp_sec

    record = episode(terrain, calls, wire=True)
    max_steps = calls if calls is not None else load_protocol().policy_calls
    with RosClient(ros_env) as client:
        deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        states = client.collect("/joint_states", JointState, deep)
        odom = client.collect("/fly_g1/odom", Odometry, deep)
        events = client.collect("/fly_g1/events", EpisodeEvent, latched_qos())
        sim = procs.start_node(
            "unitree_sim_node", ros_env, "unitree_sim_node ready", mode="lockstep", terrain=terrain,
            max_steps=max_steps, lockstep_timeout=5.0, wait_for_bridge=60.0,
        )  # fmt: skip
        bridge = procs.start_node(
            "unitree_bridge", ros_env, "unitree_bridge ready", lockstep=True, tilt_limit=1.5,
            target_fault_margin=10.0, peer_wait=0.5,
        )  # fmt: skip
        assert client.wait_until(lambda: len(states) > 0 and len(odom) > 0, 60), bridge.output()
        procs.start(
            ["ros2", "run", "fly_g1_sim", "policy_node", "--ros-args", "-p", "controller:=t_graph"], ros_env
        )
        ended = client.wait_until(lambda: any(e.kind != EpisodeEvent.RESET for e in events.messages), 300)
        assert ended, sim.output()
        want = set(range(record.steps + 1))

        def steps_of(msgs, stamp) -> set[int]:
            return {round(stamp_sec(stamp(m)) * 50) for m in msgs}

        def complete() -> bool:  # every step's state, whatever was sent twice (a re-sent LowState)
            return want <= steps_of(states.messages, lambda m: m.header.stamp) and want <= steps_of(
                odom.messages, lambda m: m.header.stamp
            )

        assert client.wait_until(complete, 30), (len(states), len(odom))
        robot = json.loads(client.call(Trigger, "/unitree_sim_node/input_stats", Trigger.Request()).message)
    assert robot["/lowcmd"]["rejected"] == 0, robot
    assert "safety:" in bridge.output() and "-> damping" not in bridge.output(), bridge.output()
    q = {round(stamp_sec(m.header.stamp) * 50): np.asarray(m.position) for m in states.messages}
    pose = {round(stamp_sec(m.header.stamp) * 50): m.pose.pose for m in odom.messages}
    for k in range(record.steps + 1):
        assert np.array_equal(q[k], f32(record.q[k])), (
            f"step {k}: max diff {np.abs(q[k] - record.q[k]).max()}"
        )
        p = pose[k]
        pos = np.array([p.position.x, p.position.y, p.position.z])
        quat = np.array([p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z])
        assert np.array_equal(pos, record.base_pos[k]), (k, pos, record.base_pos[k])
        assert np.array_equal(quat, record.base_quat[k]), (k, quat, record.base_quat[k])
    final = [e for e in events.messages if e.kind != EpisodeEvent.RESET][-1]
    assert final.step == record.steps
    if record.metrics.terminated:
        assert final.kind == EpisodeEvent.TERMINATION and final.reason == record.metrics.termination_type
    elif calls is None:
        assert final.kind == (
            EpisodeEvent.SUCCESS if record.metrics.success else EpisodeEvent.INSUFFICIENT_PROGRESS
        )


@pytest.mark.ros
def test_a_recorded_bridged_episode_opens_in_the_analysis(ros_env, procs, tmp_path):
    """`ros2 bag record -a` of a bridged lockstep episode (the bridge waits for the recorder's
    subscriptions) holds every call and the bridge's events, and `fly-g1 analyze` reads it like any bag."""
    import subprocess
    import sys

    steps, bag = 40, tmp_path / "bridged"
    rec = procs.start(["ros2", "bag", "record", "-a", "-o", str(bag)], ros_env)
    assert rec.wait_for_output("recording to", 30), rec.output()
    procs.start(
        ["ros2", "run", "fly_g1_sim", "policy_node", "--ros-args", "-p", "controller:=t_graph"], ros_env
    )
    for topic in ("/fly_g1/joint_targets", "/fly_g1/core_state"):
        assert rec.wait_for_output(f"subscribed to {topic}", 60), rec.output()
    sim = procs.start_node(
        "unitree_sim_node", ros_env, "unitree_sim_node ready", mode="lockstep", max_steps=steps,
        wait_for_bridge=90.0,
    )  # fmt: skip
    procs.start_node(
        "unitree_bridge", ros_env, "unitree_bridge ready", lockstep=True, peer_wait=0.5,
        wait_for_subscriber="recorder_node",
    )  # fmt: skip
    assert sim.wait_for_output("episode over", 120), sim.output()
    assert rec.wait_for_output("subscribed to /fly_g1/bridge/events", 10), rec.output()
    procs.stop_all()
    assert "/fly_g1/bridge/events" in (bag / "metadata.yaml").read_text()
    res = subprocess.run(
        [sys.executable, "-m", "fly_g1_study.main", "analyze", str(bag), "--out", str(tmp_path / "an"),
         "--no-images"],
        capture_output=True, text=True, timeout=300, env=ros_env,
    )  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    assert "1 runs" in res.stdout and f"GraphSteps {steps:>27}" in res.stdout, res.stdout
