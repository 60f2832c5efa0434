"""policy_node: runs a controller (t_graph | reference | hold) once per simulator observation.

Subscribes /joint_states (sensor_msgs/JointState), /imu (sensor_msgs/Imu) and /cmd_vel (geometry_msgs/Twist:
linear.x, linear.y, angular.z form the command), the last twice: reliable + transient-local (sim_node's
latched condition command) and best-effort + volatile (any publisher, e.g. a plain `ros2 topic pub /cmd_vel
...`); a sample both receive is used and counted once. When a JointState and an Imu with the same stamp have
arrived it builds the study observation with the shared builder, calls the controller and publishes
/fly_g1/joint_targets (fly_g1_msgs/JointTargets, 29 entries, stamped with the observation's stamp, step =
round(stamp * 50), header.frame_id = "<node name> pid <process id>": which policy sent them) and, for
t_graph, /fly_g1/core_state (fly_g1_msgs/CoreState).
An observation stamped earlier than the previous one (or at t = 0) starts a new episode: the controller
is reset (h = beta = 0, previous action 0). A privileged controller (r1, or reference when it means r1)
also needs /fly_g1/odom (nav_msgs/Odometry, same stamp: the base pose) and the terrain named by the latest
RESET event on /fly_g1/events; until both are there its observations are rejected.
~/set_condition (fly_g1_msgs/srv/Reset: terrain (empty: the current one), speed, yaw_offset, seed) puts
the next episode's condition in force at once: the command (speed, 0, 0) and, for a privileged
controller, the terrain. A driver that calls it before sim_node's ~/reset makes every call of the new
episode independent of the order in which /cmd_vel, /fly_g1/events and the observation arrive (they are
separate topics); a bad request (unknown terrain, values outside input_ranges) is refused and changes
nothing.
Malformed messages and values outside config/robot.yaml input_ranges (commands, joint positions and
velocities, gyro, quaternions, odometry, Substitute calls) are rejected with a message naming field, value
and range, counted per input and logged (throttled); the node keeps running. ~/input_stats
(std_srvs/srv/Trigger) answers the counts (received / rejected / lost in transport) as JSON. Another
publisher of /fly_g1/joint_targets (a second policy) is warned about every publisher_check_period s
while the set of them changes.

Interventions (t_graph only; paper, "State and input interventions"; names in
fly_g1_policy.intervention_names). intervention_node forwards the public /fly_g1/intervention/* services
to these internal ones, served here in the observation callbacks' executor (no race with a call):
  /fly_g1/policy/motor_state_reset (std_srvs/srv/SetBool): while true, h = 0 before every call;
  /fly_g1/policy/substitute (fly_g1_msgs/srv/Substitute): one of the six substitutions for the next call,
      the next N calls, or until cleared (kind "clear"); a bad request changes nothing;
  /fly_g1/policy/probe (fly_g1_msgs/srv/Probe): eq. 5 at the inputs the latest call used, as
      counterfactual calls that leave the rollout untouched.
Replies say what is now in force; with another controller they fail with a clear message. Each call's
CoreState carries what it got (motor_state_reset, substitution); every change of that is published latched
on /fly_g1/intervention/state (fly_g1_msgs/msg/InterventionState, exact first/last+1 steps, see
fly_g1_policy.intervention_events). The schedule survives episode resets.
"""

from __future__ import annotations

import os

import numpy as np
from fly_g1_msgs.msg import CoreState, EpisodeEvent, InterventionState, JointTargets
from fly_g1_msgs.srv import Probe, Reset, Substitute
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool

from fly_g1_policy import intervention_names as names
from fly_g1_policy.controllers import CONTROLLERS, make_controller
from fly_g1_policy.intervention import (
    KINDS,
    Applied,
    InterventionError,
    InterventionSchedule,
    substitution,
    valid_kinds,
)
from fly_g1_policy.intervention_events import AppliedTracker, StateChange
from fly_g1_policy.intervention_probe import ProbeInputs, probe
from fly_g1_policy.node_params import policy_rules
from fly_g1_sim import joints
from fly_g1_sim.bridge import (
    TOPIC_CMD_VEL,
    TOPIC_CORE_STATE,
    TOPIC_EVENTS,
    TOPIC_IMU,
    TOPIC_INTERVENTION,
    TOPIC_JOINT_STATES,
    TOPIC_ODOM,
    TOPIC_TARGETS,
    MessageError,
    joint_arrays,
    reading_from_msgs,
    sec_to_stamp,
    stamp_to_sec,
)
from fly_g1_sim.input_ranges import (
    InputCounters,
    check_array,
    check_command,
    check_unit_quaternion,
    input_ranges,
)
from fly_g1_sim.lockstep import episode_terrain, reset_problems
from fly_g1_sim.node_config import node_defaults
from fly_g1_sim.nodes.base import (
    add_parameter_rules,
    create_counted_subscription,
    create_input_stats_service,
    declare_parameters,
    run_node,
    usage,
    watch_publishers,
)
from fly_g1_sim.robot import robot_params
from fly_g1_sim.runner import make_observation
from fly_g1_sim.terrain import terrain_names

NAME = "policy_node"
PARAM_HELP = {
    "controller": " | ".join(CONTROLLERS),
    "checkpoint": "ONNX checkpoint for t_graph or r1 (empty: config/models.yaml)",
    "command_vx": "[m/s] forward command until /cmd_vel arrives",
    "command_vy": "[m/s] lateral command until /cmd_vel arrives",
    "command_yaw_rate": "[rad/s] yaw-rate command until /cmd_vel arrives",
    "publish_full_state": "include the full core state h in /fly_g1/core_state",
    "substitution_depth": "magnitude of the depth substitutions (normalised depth units)",
    "error_throttle": "[s] throttle of bad-input error logs",
    "publisher_check_period": "[s] look for other publishers of /fly_g1/joint_targets this often",
    "motor_state_reset": "start with the motor-state reset on (h = 0 before every call; t_graph only)",
}


COMMAND_PARAMS = ("command_vx", "command_vy", "command_yaw_rate")
"""The parameters of the command's three entries (vx [m/s], vy [m/s], yaw rate [rad/s])."""

LATCHED = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""/fly_g1/events (subscribed) and /fly_g1/intervention/state (published): reliable, transient-local."""


class PolicyNode(Node):
    """A controller called once per observation (JointState + Imu [+ Odometry] of one stamp), with the
    study's interventions on T_graph (schedule and tracker in fly_g1_policy.intervention*)."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.rules = policy_rules(node_defaults("policy", NAME))
        self.cfg = declare_parameters(self, "policy", NAME, self.rules, PARAM_HELP)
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
        self.ranges = input_ranges()
        self.counters = InputCounters()
        self.counters.declare(
            TOPIC_JOINT_STATES,
            TOPIC_IMU,
            TOPIC_CMD_VEL,
            "observation",
            "motor_state_reset",
            "substitute",
            "~/set_condition",
        )
        self._seen_cmd: dict[tuple[int, int], None] = {}  # (source stamp, sequence) of recent /cmd_vel
        self.pub_targets = self.create_publisher(JointTargets, TOPIC_TARGETS, 10)
        self.pub_core = self.create_publisher(CoreState, TOPIC_CORE_STATE, 10)
        for kind, msg_type, topic in (("js", JointState, TOPIC_JOINT_STATES), ("imu", Imu, TOPIC_IMU)):
            create_counted_subscription(
                self, msg_type, topic, lambda m, k=kind: self._on_part(k, m), 10, self.counters
            )
        self.privileged = bool(getattr(self.controller, "privileged", False))
        self.terrain = None
        if self.privileged:
            self.counters.declare(TOPIC_ODOM)
            create_counted_subscription(
                self, Odometry, TOPIC_ODOM, lambda m: self._on_part("odom", m), 10, self.counters
            )
            self.create_subscription(EpisodeEvent, TOPIC_EVENTS, self._on_event, LATCHED)
        self._needed = 3 if self.privileged else 2
        latched_cmd = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        # a volatile publisher is incompatible with this one by design: the best-effort one takes it
        quiet = SubscriptionEventCallbacks(incompatible_qos=lambda _event: None)
        self.create_subscription(Twist, TOPIC_CMD_VEL, self._on_cmd, latched_cmd, event_callbacks=quiet)
        any_cmd = QoSProfile(
            depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
        )
        create_counted_subscription(self, Twist, TOPIC_CMD_VEL, self._on_cmd, any_cmd, self.counters)
        self.tgraph = getattr(self.controller, "tgraph", None)
        self.schedule = InterventionSchedule()
        if self.cfg["motor_state_reset"]:
            if self.tgraph is None:
                raise ValueError("motor_state_reset:=true needs controller t_graph")
            self.schedule.set_motor_state_reset(True)
        self.tracker = AppliedTracker(1.0 / self.hz)
        self._last_step: int | None = None
        self._substitutions = {}
        if self.tgraph is not None:
            shapes = {k: tuple(v) for k, v in self.tgraph.checkpoint.input_shapes.items()}
            depth = float(self.cfg["substitution_depth"])
            self._substitutions = {k: substitution(k, shapes, depth) for k in KINDS}
        self.pub_state = self.create_publisher(InterventionState, TOPIC_INTERVENTION, LATCHED)
        self.create_service(SetBool, names.POLICY_SRV_MOTOR_STATE_RESET, self._srv_reset)
        self.create_service(Substitute, names.POLICY_SRV_SUBSTITUTE, self._srv_substitute)
        self.create_service(Probe, names.POLICY_SRV_PROBE, self._srv_probe)
        self.create_service(Reset, "~/set_condition", self._srv_set_condition)
        create_input_stats_service(self, self.counters)
        add_parameter_rules(self, self.rules, self._apply_parameter)
        self.source = f"{self.get_fully_qualified_name()} pid {os.getpid()}"
        """header.frame_id of the targets: which policy sent them (lockstep sim_node holds to one)."""
        watch_publishers(self, TOPIC_TARGETS, float(self.cfg["publisher_check_period"]))
        source = getattr(getattr(self.controller, "tgraph", None), "checkpoint", None)
        self.get_logger().info(
            f"policy_node ready: controller={self.controller.name}"
            + (f" checkpoint={source.path}" if source is not None else "")
        )

    def _apply_parameter(self, name: str, value: object) -> str | None:
        """Put a changed (checked, not read-only) parameter in force at once: the command (until the next
        /cmd_vel), the motor-state reset (t_graph only, as its service), the others where they are read."""
        if name == "motor_state_reset":
            problem = self._no_interventions()
            if problem:
                return f"motor_state_reset: {problem}"
            self.schedule.set_motor_state_reset(bool(value))
            self._publish_changes(self.tracker.on_request(self.schedule.upcoming()))
        elif name in COMMAND_PARAMS:
            self.command[COMMAND_PARAMS.index(name)] = float(value)
        self.cfg[name] = value
        return None

    def _reject(self, what: str, exc: Exception, counted: str | None = None) -> None:
        """Count a rejection of input ``counted`` (default ``what``) and log it, throttled; ``what``
        groups the log's running count (observation = /joint_states, /imu, /fly_g1/odom, pairing)."""
        self.counters.rejected(counted or what)
        if what == "observation":
            self.rejected += 1
            count = self.rejected
        else:
            count = self.counters.get(what)[1]
        self.get_logger().error(
            f"rejected {what} ({count} so far): {exc}",
            throttle_duration_sec=float(self.cfg["error_throttle"]),
        )

    # ------------------------------------------------------------------ interventions
    def _no_interventions(self) -> str | None:
        if self.tgraph is None:
            running = self.controller.name
            return f"interventions need controller t_graph (this policy_node runs '{running}')"
        return None

    def _publish_changes(self, changes: list[StateChange]) -> None:
        for change in changes:
            msg = InterventionState(
                step=change.step,
                motor_state_reset=change.applied.motor_state_reset,
                substitution=change.applied.substitution,
            )
            sec_to_stamp(change.time, msg.header.stamp)
            self.pub_state.publish(msg)

    def _srv_reset(self, req, res):
        self.counters.received("motor_state_reset")
        problem = self._no_interventions()
        if problem:
            res.success, res.message = False, problem
            return res
        self.schedule.set_motor_state_reset(bool(req.data))
        self._publish_changes(self.tracker.on_request(self.schedule.upcoming()))
        res.success, res.message = True, self.schedule.describe()
        self.get_logger().info(f"motor_state_reset request data={req.data}: {res.message}")
        return res

    def _srv_substitute(self, req, res):
        res.valid_kinds = list(valid_kinds())
        self.counters.received("substitute")
        problem = self._no_interventions()
        if problem:
            res.success, res.message = False, problem
            return res
        try:
            self.schedule.set_substitution(req.kind, int(req.calls))
        except InterventionError as exc:
            self.counters.rejected("substitute")
            res.success, res.message = False, f"{exc}; nothing changed ({self.schedule.describe()})"
            return res
        self._publish_changes(self.tracker.on_request(self.schedule.upcoming()))
        res.success, res.message = True, self.schedule.describe()
        self.get_logger().info(f"substitute request {req.kind} calls={req.calls}: {res.message}")
        return res

    def _srv_probe(self, req, res):
        problem = self._no_interventions()
        if problem is None and self.tgraph.last_inputs is None:
            problem = "no policy call yet in this episode: nothing recorded to probe"
        if problem:
            res.success, res.message = False, problem
            return res
        deltas = probe(self.tgraph, ProbeInputs.last_call(self.tgraph), float(self.cfg["substitution_depth"]))
        res.success = True
        res.step = int(self._last_step or 0)
        res.kinds = list(deltas)
        res.delta = [float(v) for v in deltas.values()]
        res.message = f"probe at the inputs of call {res.step} (eq. 5, raw action inf-norm)"
        return res

    def _srv_set_condition(self, req: Reset.Request, res: Reset.Response) -> Reset.Response:
        """The next episode's condition: command (speed [m/s], 0, 0) and, privileged, the terrain."""
        self.counters.received("~/set_condition")
        terrain = req.terrain or (self.terrain.name if self.terrain is not None else "")
        problems = reset_problems(terrain or terrain_names()[0], req.speed, req.yaw_offset, self.ranges)
        if self.privileged and not terrain:
            problems.append("a privileged controller needs the terrain (empty: none known yet)")
        if problems:
            self.counters.rejected("~/set_condition")
            res.success, res.message = False, "; ".join(problems) + "; nothing changed"
            return res
        if self.privileged:
            self.terrain = episode_terrain(terrain, int(req.seed))
        self.command = np.array([float(req.speed), 0.0, 0.0])
        res.success = True
        res.message = f"condition: command {self._command_text()}" + (
            f", terrain {terrain} (seed {req.seed})" if self.privileged else ""
        )
        return res

    def _on_cmd(self, msg, info) -> None:
        """A /cmd_vel sample (``info``: rclpy's message info) from either subscription, used once."""
        key = (int(info.get("source_timestamp", 0)), int(info.get("publication_sequence_number", 0)))
        if key != (0, 0):
            if key in self._seen_cmd:
                return  # the same sample through the other /cmd_vel subscription
            self._seen_cmd[key] = None
            if len(self._seen_cmd) > 64:
                del self._seen_cmd[next(iter(self._seen_cmd))]
        self.counters.received(TOPIC_CMD_VEL)
        try:
            cmd = check_command(msg.linear.x, msg.linear.y, msg.angular.z, self.ranges)
        except MessageError as exc:
            self._reject(TOPIC_CMD_VEL, MessageError(f"{exc}; the command stays {self._command_text()}"))
            return
        self.command = cmd

    def _command_text(self) -> str:
        vx, vy, wz = (float(v) for v in self.command)
        return f"(linear.x {vx:.3g} m/s, linear.y {vy:.3g} m/s, angular.z {wz:.3g} rad/s)"

    def _check_part(self, kind: str, msg) -> None:
        """MessageError unless one observation part is usable on its own (names, lengths, ranges)."""
        if kind == "js":
            joint_arrays(msg.name, msg.position, msg.velocity, self.ranges)
        elif kind == "imu":
            o, g = msg.orientation, msg.angular_velocity
            gyro = np.array([g.x, g.y, g.z], dtype=np.float64)
            if not (np.all(np.isfinite([o.w, o.x, o.y, o.z])) and np.all(np.isfinite(gyro))):
                raise MessageError("imu contains NaN or inf")
            tol = self.ranges.quaternion_norm_tolerance
            check_unit_quaternion("imu orientation", np.array([o.w, o.x, o.y, o.z]), tol)
            check_array("angular_velocity", gyro, self.ranges.gyro, ("x", "y", "z"))
        else:
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            check_array("pose.position", np.array([p.x, p.y, p.z]), self.ranges.odom_position, "xyz")
            tol = self.ranges.quaternion_norm_tolerance
            check_unit_quaternion("pose.orientation", np.array([q.w, q.x, q.y, q.z]), tol)

    def _on_part(self, kind: str, msg) -> None:
        topic = {"js": TOPIC_JOINT_STATES, "imu": TOPIC_IMU, "odom": TOPIC_ODOM}[kind]
        self.counters.received(topic)
        try:
            self._check_part(kind, msg)
        except (MessageError, ValueError, TypeError) as exc:
            self._reject("observation", exc, counted=topic)
            return
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        parts = self._pending.setdefault(key, {})
        parts[kind] = msg
        if len(parts) < self._needed:
            if len(self._pending) > 8:  # drop stale halves (e.g. a lost Imu)
                for old in sorted(self._pending)[:-8]:
                    del self._pending[old]
            return
        del self._pending[key]
        for old in [k for k in self._pending if k < key]:
            del self._pending[old]
        self._act(parts["js"], parts["imu"], parts.get("odom"))

    def _on_event(self, msg) -> None:
        if msg.kind != EpisodeEvent.RESET:
            return
        from fly_g1_sim.terrain import make_terrain

        try:
            self.terrain = make_terrain(msg.terrain, int(msg.seed) or None)
        except Exception as exc:  # an unknown terrain name: keep rejecting until a valid RESET
            self.terrain = None
            self._reject("/fly_g1/events RESET", exc)
            return
        self.get_logger().info(f"terrain for privileged inputs: {msg.terrain} (seed {msg.seed})")

    def _privileged(self, odom) -> dict[str, object]:
        """Base pose (odometry) and ground query (terrain of the last RESET) for a privileged call."""
        if self.terrain is None:
            raise MessageError("no RESET event on /fly_g1/events yet: the terrain is unknown")
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        pos = np.array([p.x, p.y, p.z], dtype=np.float64)
        quat = np.array([q.w, q.x, q.y, q.z], dtype=np.float64)
        if (
            not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)))
            or abs(np.linalg.norm(quat) - 1) > 1e-3
        ):
            raise MessageError("odometry pose is not finite or its quaternion is not unit")
        return {"base_pos": pos, "base_quat": quat, "ground_height": self.terrain.ground_height}

    def _act(self, js, imu, odom=None) -> None:
        try:
            reading = reading_from_msgs(js, imu)
            extra = self._privileged(odom) if self.privileged else {}
        except MessageError as exc:
            self._reject("observation", exc)
            return
        t = stamp_to_sec(js.header.stamp)
        if self._last_stamp is None or t <= 0.0 or t < self._last_stamp:
            self.controller.reset()
            self.prev_raw = np.zeros(joints.NUM_POLICY_JOINTS)
            self._pending.clear()  # halves left from the previous episode never pair with this one's
        self._last_stamp = t
        step = round(t * self.hz)
        obs = make_observation(step, t, reading, self.command.copy(), self.prev_raw, **extra)
        applied = Applied()
        if self.tgraph is not None:
            applied = self.schedule.take_call()
            self.tgraph.reset_state_every_call = applied.motor_state_reset
            if applied.substitution:
                self.tgraph.substitute(**self._substitutions[applied.substitution])
        out = self.controller.act(obs)
        self.prev_raw = np.asarray(out.raw_action, dtype=np.float64)
        msg = JointTargets(
            step=step,
            name=list(joints.SDK_JOINT_NAMES),
            position=np.asarray(out.targets, dtype=np.float64).tolist(),
        )
        msg.header.stamp = js.header.stamp
        msg.header.frame_id = self.source
        self.pub_targets.publish(msg)
        self._last_step = step
        tg = self.tgraph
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
                motor_state_reset=applied.motor_state_reset,
                substitution=applied.substitution,
            )
            core.header.stamp = js.header.stamp
            self.pub_core.publish(core)
            self._publish_changes(self.tracker.on_call(step, t, applied, self.schedule.upcoming()))


def main(args: list[str] | None = None) -> int:
    """``ros2 run fly_g1_sim policy_node``: ``args`` is the command line (default ``sys.argv``)."""
    return run_node(
        NAME, PolicyNode, lambda: usage(NAME, __doc__.split("\n\n")[0], "policy", NAME, PARAM_HELP), args
    )
