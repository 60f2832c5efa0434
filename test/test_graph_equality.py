"""The lockstep ROS path (sim_node + policy_node) and the headless runner give the same trajectory.

Both feed the one observation builder and action map with the same float64 values (JointState/Imu carry
float64 unchanged), so the joint trajectories must be bit-identical, step for step, including the step at
which a termination rule fires.
"""

from __future__ import annotations

import numpy as np
import pytest

from fly_g1_policy.controllers import make_controller
from fly_g1_sim.runner import run_episode

pytestmark = pytest.mark.ros

STEPS = 100


@pytest.mark.parametrize("controller", ["reference", "t_graph"])
def test_lockstep_graph_matches_headless_runner(ros_env, procs, controller):
    from fly_g1_msgs.msg import EpisodeEvent
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from test_support.rosclient import RosClient, latched_qos, stamp_sec

    record = run_episode(make_controller(controller), "flat", 0.5, 0.0, max_calls=STEPS)

    with RosClient(ros_env) as client:
        deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        states = client.collect("/joint_states", JointState, deep)
        events = client.collect("/fly_g1/events", EpisodeEvent, latched_qos())
        sim_args = ["mode:=lockstep", f"max_steps:={STEPS}", "lockstep_timeout:=5.0", "wait_for_policy:=60.0"]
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
        assert client.wait_until(lambda: len(states) > 0, 60), sim.output()
        policy_args = ["--ros-args", "-p", f"controller:={controller}"]
        procs.start(["ros2", "run", "fly_g1_sim", "policy_node", *policy_args], ros_env)
        ended = client.wait_until(lambda: any(e.kind != EpisodeEvent.RESET for e in events.messages), 90)
        assert ended, sim.output()
        client.wait_until(lambda: len(states) >= record.steps + 1, 5)
        client.wait_until(lambda: "episode over" in sim.output(), 10)  # logged just after the event

    assert "missed deadlines 0" in sim.output(), sim.output()
    got = {round(stamp_sec(m.header.stamp) * 50): np.asarray(m.position) for m in states.messages}
    assert len(got) >= record.steps + 1
    for k in range(record.steps + 1):
        assert np.array_equal(got[k], record.q[k]), f"step {k}: max diff {np.abs(got[k] - record.q[k]).max()}"
    final = [e for e in events.messages if e.kind != EpisodeEvent.RESET][-1]
    assert final.step == record.steps
    if record.metrics.terminated:
        assert final.kind == EpisodeEvent.TERMINATION and final.reason == record.metrics.termination_type
