"""The lockstep ROS path (sim_node + policy_node) and the headless runner give the same trajectory.

Both feed the one observation builder and action map with the same float64 values (JointState/Imu carry
float64 unchanged), so the joint trajectories and the base pose must be bit-identical, step for step,
including the step at which a termination rule fires; whole protocol episodes on flat ground and on stairs
with the shipped T_graph are marked slow.
"""

from __future__ import annotations

import numpy as np
import pytest

from fly_g1_policy.controllers import make_controller
from fly_g1_sim.runner import run_episode

pytestmark = pytest.mark.ros

SHORT = 100
"""Policy calls of the quick check; None: the whole protocol episode (600 calls, or until termination)."""


@pytest.mark.parametrize(
    ("controller", "terrain", "calls"),
    [
        ("reference", "flat", SHORT),
        ("t_graph", "flat", SHORT),
        pytest.param("t_graph", "flat", None, marks=pytest.mark.slow, id="t_graph-flat-full"),
        pytest.param("t_graph", "upstairs", None, marks=pytest.mark.slow, id="t_graph-upstairs-full"),
    ],
)
def test_lockstep_graph_matches_headless_runner(ros_env, procs, controller, terrain, calls):
    """Joint positions and base pose (position, orientation) of every step, the step count and the ending
    are bit-identical between the lockstep graph and the headless runner (shipped checkpoints)."""
    from fly_g1_msgs.msg import EpisodeEvent
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from fly_g1_sim.episode import load_protocol
    from test_support.rosclient import RosClient, latched_qos, stamp_sec

    record = run_episode(make_controller(controller), terrain, 0.5, 0.0, max_calls=calls)
    max_steps = calls if calls is not None else load_protocol().policy_calls

    with RosClient(ros_env) as client:
        deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        states = client.collect("/joint_states", JointState, deep)
        odom = client.collect("/fly_g1/odom", Odometry, deep)
        events = client.collect("/fly_g1/events", EpisodeEvent, latched_qos())
        sim_args = [
            "mode:=lockstep",
            f"terrain:={terrain}",
            f"max_steps:={max_steps}",
            "lockstep_timeout:=5.0",
            "wait_for_policy:=60.0",
        ]
        sim = procs.start(
            [
                "ros2",
                "run",
                "fly_g1_sim",
                "sim_node",
                "--ros-args",
                *[x for a in sim_args for x in ("-p", a)],
            ],
            ros_env,
        )
        # the sim re-sends observation 0 until a policy answers: once we hear it, we are matched
        assert client.wait_until(lambda: len(states) > 0 and len(odom) > 0, 60), sim.output()
        policy_args = ["--ros-args", "-p", f"controller:={controller}"]
        procs.start(["ros2", "run", "fly_g1_sim", "policy_node", *policy_args], ros_env)
        ended = client.wait_until(lambda: any(e.kind != EpisodeEvent.RESET for e in events.messages), 300)
        assert ended, sim.output()
        n = record.steps + 1
        assert client.wait_until(lambda: len(states) >= n and len(odom) >= n, 30), (len(states), len(odom))
        client.wait_until(lambda: "episode over" in sim.output(), 10)  # logged just after the event

    assert "missed deadlines 0" in sim.output(), sim.output()
    q = {round(stamp_sec(m.header.stamp) * 50): np.asarray(m.position) for m in states.messages}
    pose = {round(stamp_sec(m.header.stamp) * 50): m.pose.pose for m in odom.messages}
    for k in range(record.steps + 1):
        assert np.array_equal(q[k], record.q[k]), f"step {k}: max diff {np.abs(q[k] - record.q[k]).max()}"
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
