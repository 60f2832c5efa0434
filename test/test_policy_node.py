"""policy_node over ROS: malformed observations are rejected with a clear, throttled error and the node
answers the next good one; an unknown controller is a clear error exit.

An in-test publisher plays the simulator (JointState + Imu pairs with the same stamp, one per call).
"""

from __future__ import annotations

import math
import subprocess

import pytest

from test_support.rosenv import observation

pytestmark = pytest.mark.ros

PERIOD = 0.02


def _short_joint_state(js, imu):
    js.name, js.position, js.velocity = js.name[:28], js.position[:28], js.velocity[:28]


def _nan_position(js, imu):
    js.position = [math.nan, *js.position[1:]]


def _unknown_joint(js, imu):
    js.name = ["no_such_joint", *js.name[1:]]


def _missing_velocity(js, imu):
    js.velocity = []


def _nan_gyro(js, imu):
    imu.angular_velocity.y = math.nan


def _not_unit_quaternion(js, imu):
    imu.orientation.w = 0.5


BAD = {
    "short_joint_state": (
        _short_joint_state,
        "joint state needs 29 names/positions/velocities, got 28/28/28",
    ),
    "nan_position": (_nan_position, "joint state contains NaN or inf"),
    "unknown_joint": (_unknown_joint, "unknown or repeated joint name 'no_such_joint'"),
    "missing_velocity": (_missing_velocity, "joint state needs 29 names/positions/velocities, got 29/29/0"),
    "nan_gyro": (_nan_gyro, "imu contains NaN or inf"),
    "not_unit_quaternion": (_not_unit_quaternion, "imu orientation is not a unit quaternion"),
}


class Policy:
    """A running policy_node and an in-test client publishing observations and collecting targets."""

    def __init__(self, ros, proc) -> None:
        from fly_g1_msgs.msg import JointTargets
        from sensor_msgs.msg import Imu, JointState

        from fly_g1_sim.bridge import TOPIC_IMU, TOPIC_JOINT_STATES, TOPIC_TARGETS

        self.ros, self.proc, self.step = ros, proc, 0
        self.targets = ros.collect(TOPIC_TARGETS, JointTargets, 100)
        self.pub_js = ros.publisher(TOPIC_JOINT_STATES, JointState)
        self.pub_imu = ros.publisher(TOPIC_IMU, Imu)
        for topic in (TOPIC_JOINT_STATES, TOPIC_IMU):
            assert ros.wait_for_subscribers(topic, timeout=20), proc.output()
        assert ros.wait_for_publishers(TOPIC_TARGETS, timeout=20), proc.output()

    def send(self, spoil=None) -> int:
        """Publish the next observation (``spoil(js, imu)`` may corrupt it); returns its step."""
        self.step += 1
        js, imu = observation(self.step * PERIOD)
        if spoil is not None:
            spoil(js, imu)
        self.pub_imu.publish(imu)
        self.pub_js.publish(js)
        return self.step

    def answered(self, step: int, timeout: float = 10.0) -> bool:
        return self.ros.wait_until(lambda: any(m.step == step for m in self.targets.messages), timeout)


@pytest.fixture
def policy(ros_env, procs):
    from test_support.rosclient import RosClient

    proc = procs.start_node(
        "policy_node", ros_env, "policy_node ready", controller="t_graph", error_throttle=0.0
    )
    with RosClient(ros_env) as ros:
        node = Policy(ros, proc)
        assert node.answered(node.send()), proc.output()  # a good observation is answered
        yield node


@pytest.mark.parametrize("bad", list(BAD))
def test_bad_observation_rejected_and_next_good_answered(policy, bad: str) -> None:
    spoil, reason = BAD[bad]
    rejected = policy.send(spoil)
    good = policy.send()
    assert policy.answered(good), policy.proc.output()
    assert not any(m.step == rejected for m in policy.targets.messages)
    assert policy.proc.wait_for_output(f"rejected observation (1 so far): {reason}", timeout=5), (
        policy.proc.output()
    )
    assert policy.proc.proc.poll() is None


def test_rejection_errors_are_throttled(ros_env, procs) -> None:
    from test_support.rosclient import RosClient

    proc = procs.start_node(
        "policy_node", ros_env, "policy_node ready", controller="hold", error_throttle=30.0
    )
    with RosClient(ros_env) as ros:
        node = Policy(ros, proc)
        assert node.answered(node.send()), proc.output()
        for _ in range(5):
            node.send(_nan_position)
        assert node.answered(node.send()), proc.output()
    assert proc.output().count("rejected observation") == 1, proc.output()


def test_unknown_controller_is_a_clear_error_exit(ros_env) -> None:
    cmd = ["ros2", "run", "fly_g1_sim", "policy_node", "--ros-args", "-p", "controller:=bogus"]
    result = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode != 0
    needle = "bad parameter: controller = 'bogus' is not one of: t_graph, reference, r1, fastsac, hold"
    assert needle in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


@pytest.fixture(scope="module")
def r1_checkpoint(tmp_path_factory):
    from fly_g1_policy.rl.run import RLTrainer

    out = tmp_path_factory.mktemp("r1")
    return RLTrainer("rl_smoke", out).export(out / "r1.onnx")  # the warm start, untrained: shapes suffice


def test_privileged_r1_waits_for_terrain_then_acts(ros_env, procs, r1_checkpoint) -> None:
    from fly_g1_msgs.msg import EpisodeEvent
    from nav_msgs.msg import Odometry

    from fly_g1_sim.bridge import TOPIC_EVENTS, TOPIC_ODOM
    from test_support.rosclient import RosClient, latched_qos

    proc = procs.start_node(
        "policy_node", ros_env, "policy_node ready", controller="r1", checkpoint=str(r1_checkpoint),
        error_throttle=0.0,
    )  # fmt: skip
    with RosClient(ros_env) as ros:
        pub_odom = ros.publisher(TOPIC_ODOM, Odometry)
        pub_events = ros.publisher(TOPIC_EVENTS, EpisodeEvent, latched_qos(10))
        node = Policy(ros, proc)
        assert ros.wait_for_subscribers(TOPIC_ODOM, timeout=20), proc.output()

        def send_with_odom() -> int:
            odom = Odometry()
            js, _ = observation((node.step + 1) * PERIOD)
            odom.header.stamp = js.header.stamp
            odom.pose.pose.position.z = 0.78
            odom.pose.pose.orientation.w = 1.0
            pub_odom.publish(odom)
            return node.send()

        blind = send_with_odom()
        assert proc.wait_for_output("the terrain is unknown", timeout=10), proc.output()
        pub_events.publish(EpisodeEvent(kind=EpisodeEvent.RESET, terrain="upstairs", seed=0))
        assert proc.wait_for_output("terrain for privileged inputs: upstairs", timeout=10), proc.output()
        step = send_with_odom()
        assert node.answered(step), proc.output()
        assert not any(m.step == blind for m in node.targets.messages)


def test_set_condition_puts_command_and_terrain_in_force_at_once(ros_env, procs, r1_checkpoint) -> None:
    """~/set_condition (the study's live graph calls it before sim_node's ~/reset): a bad request changes
    nothing; a good one gives a privileged controller its terrain without any RESET event."""
    from fly_g1_msgs.srv import Reset
    from nav_msgs.msg import Odometry

    from fly_g1_sim.bridge import TOPIC_ODOM
    from test_support.rosclient import RosClient

    proc = procs.start_node(
        "policy_node", ros_env, "policy_node ready", controller="r1", checkpoint=str(r1_checkpoint),
        error_throttle=0.0,
    )  # fmt: skip
    with RosClient(ros_env) as ros:
        pub_odom = ros.publisher(TOPIC_ODOM, Odometry)
        node = Policy(ros, proc)
        assert ros.wait_for_subscribers(TOPIC_ODOM, timeout=20), proc.output()
        srv = "/policy_node/set_condition"
        bad = ros.call(Reset, srv, Reset.Request(terrain="lava", speed=0.3), timeout=15)
        assert (
            not bad.success and "unknown terrain 'lava'" in bad.message and "nothing changed" in bad.message
        )
        assert not ros.call(Reset, srv, Reset.Request(speed=0.3), timeout=15).success  # r1 needs a terrain
        res = ros.call(Reset, srv, Reset.Request(terrain="upstairs", speed=0.3, yaw_offset=0.05), timeout=15)
        assert res.success and "linear.x 0.3 m/s" in res.message and "terrain upstairs" in res.message, res
        odom = Odometry()
        js, _ = observation((node.step + 1) * PERIOD)
        odom.header.stamp = js.header.stamp
        odom.pose.pose.position.z = 0.78
        odom.pose.pose.orientation.w = 1.0
        pub_odom.publish(odom)
        assert node.answered(node.send()), proc.output()
