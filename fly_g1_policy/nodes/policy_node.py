"""policy_node: runs a controller (t_graph | reference | hold) once per simulator observation.

Subscribes /joint_states (sensor_msgs/JointState), /imu (sensor_msgs/Imu) and /cmd_vel
(geometry_msgs/Twist: linear.x, linear.y, angular.z form the command). When a JointState and an Imu with
the same stamp have arrived it builds the study observation with the shared builder, calls the controller
and publishes /fly_g1/joint_targets (fly_g1_msgs/JointTargets, 29 entries, stamped with the observation's
stamp, step = round(stamp * 50)) and, for t_graph, /fly_g1/core_state (fly_g1_msgs/CoreState).
An observation stamped earlier than the previous one (or at t = 0) starts a new episode: the controller
is reset (h = beta = 0, previous action 0). Malformed messages are rejected, counted and logged
(throttled); the node keeps running.
"""

from __future__ import annotations

import numpy as np

from fly_g1_policy.controllers import CONTROLLERS, make_controller
from fly_g1_sim import joints
from fly_g1_sim.bridge import (
    TOPIC_CMD_VEL,
    TOPIC_CORE_STATE,
    TOPIC_IMU,
    TOPIC_JOINT_STATES,
    TOPIC_TARGETS,
    MessageError,
    reading_from_msgs,
    stamp_to_sec,
)
from fly_g1_sim.nodes.base import declare_parameters, run_node, usage
from fly_g1_sim.robot import robot_params
from fly_g1_sim.runner import make_observation

NAME = "policy_node"
PARAM_HELP = {
    "controller": " | ".join(CONTROLLERS),
    "checkpoint": "ONNX checkpoint for t_graph (empty: config/models.yaml)",
    "command_vx": "[m/s] forward command until /cmd_vel arrives",
    "command_vy": "[m/s] lateral command until /cmd_vel arrives",
    "command_yaw_rate": "[rad/s] yaw-rate command until /cmd_vel arrives",
    "publish_full_state": "include the full core state h in /fly_g1/core_state",
}


def make_node():
    from fly_g1_msgs.msg import CoreState, JointTargets
    from geometry_msgs.msg import Twist
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState

    class PolicyNode(Node):
        def __init__(self) -> None:
            super().__init__(NAME)
            self.cfg = declare_parameters(self, "policy", NAME)
            self.controller = make_controller(self.cfg["controller"], self.cfg["checkpoint"])
            self.hz = robot_params().policy_hz
            self.command = np.array(
                [self.cfg["command_vx"], self.cfg["command_vy"], self.cfg["command_yaw_rate"]],
                dtype=np.float64,
            )
            self._pending: dict[tuple[int, int], dict[str, object]] = {}
            self._last_stamp: float | None = None
            self.prev_raw = np.zeros(joints.NUM_POLICY_JOINTS)
            self.rejected = 0
            self.calls = 0
            self.pub_targets = self.create_publisher(JointTargets, TOPIC_TARGETS, 10)
            self.pub_core = self.create_publisher(CoreState, TOPIC_CORE_STATE, 10)
            self.create_subscription(JointState, TOPIC_JOINT_STATES, lambda m: self._on_part("js", m), 10)
            self.create_subscription(Imu, TOPIC_IMU, lambda m: self._on_part("imu", m), 10)
            self.create_subscription(
                Twist,
                TOPIC_CMD_VEL,
                self._on_cmd,
                QoSProfile(
                    depth=1,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                ),
            )
            self._msg_types = (JointTargets, CoreState)
            source = getattr(getattr(self.controller, "tgraph", None), "checkpoint", None)
            self.get_logger().info(
                f"policy_node ready: controller={self.controller.name}"
                + (f" checkpoint={source.path}" if source is not None else "")
            )

        def _reject(self, what: str, exc: Exception) -> None:
            self.rejected += 1
            self.get_logger().error(
                f"rejected {what} ({self.rejected} so far): {exc}", throttle_duration_sec=2.0
            )

        def _on_cmd(self, msg) -> None:
            cmd = np.array([msg.linear.x, msg.linear.y, msg.angular.z], dtype=np.float64)
            if not np.all(np.isfinite(cmd)):
                self._reject("/cmd_vel", MessageError("command contains NaN or inf"))
                return
            self.command = cmd

        def _on_part(self, kind: str, msg) -> None:
            key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            parts = self._pending.setdefault(key, {})
            parts[kind] = msg
            if len(parts) < 2:
                if len(self._pending) > 8:  # drop stale halves (e.g. a lost Imu)
                    for old in sorted(self._pending)[:-8]:
                        del self._pending[old]
                return
            del self._pending[key]
            for old in [k for k in self._pending if k < key]:
                del self._pending[old]
            self._act(parts["js"], parts["imu"])

        def _act(self, js, imu) -> None:
            try:
                reading = reading_from_msgs(js, imu)
            except MessageError as exc:
                self._reject("observation", exc)
                return
            t = stamp_to_sec(js.header.stamp)
            if self._last_stamp is None or t <= 0.0 or t < self._last_stamp:
                self.controller.reset()
                self.prev_raw = np.zeros(joints.NUM_POLICY_JOINTS)
            self._last_stamp = t
            step = round(t * self.hz)
            obs = make_observation(step, t, reading, self.command.copy(), self.prev_raw)
            out = self.controller.act(obs)
            self.prev_raw = np.asarray(out.raw_action, dtype=np.float64)
            JointTargets, CoreState = self._msg_types
            msg = JointTargets(
                step=step,
                name=list(joints.SDK_JOINT_NAMES),
                position=np.asarray(out.targets, dtype=np.float64).tolist(),
            )
            msg.header.stamp = js.header.stamp
            self.pub_targets.publish(msg)
            self.calls += 1
            tg = getattr(self.controller, "tgraph", None)
            if tg is not None:
                h = tg.h
                labels = self.controller.labels
                core = CoreState(
                    step=step,
                    class_names=list(labels.class_names),
                    class_means=labels.class_means(h).astype(np.float32).tolist(),
                    group_names=list(labels.group_names),
                    group_means=labels.group_means(h).astype(np.float32).tolist(),
                    z_norm=float(np.linalg.norm(self.controller.last_z)),
                    action=np.asarray(out.raw_action, np.float32).tolist(),
                    h=h.tolist() if self.cfg["publish_full_state"] else [],
                    motor_state_reset=bool(tg.reset_state_every_call),
                    substitution="",
                )
                core.header.stamp = js.header.stamp
                self.pub_core.publish(core)

    return PolicyNode()


def main(argv: list[str] | None = None) -> int:
    return run_node(
        NAME, make_node, lambda: usage(NAME, __doc__.split("\n\n")[0], "policy", NAME, PARAM_HELP), argv
    )
