"""sim_node: the simulated G1 (MuJoCo, the study's contract) as a ROS 2 node.

Publishes, once per 50 Hz policy period (stamped with sim time):
  /joint_states (sensor_msgs/JointState, 29 joints, SDK order), /imu (sensor_msgs/Imu, pelvis IMU site),
  /clock (rosgraph_msgs/Clock), /fly_g1/odom (nav_msgs/Odometry: base ground truth, twist in the body
  frame), and /fly_g1/events (fly_g1_msgs/EpisodeEvent: reset, termination, success) and, latched at each
  reset, the condition's command on /cmd_vel (geometry_msgs/Twist).
Subscribes /fly_g1/joint_targets (fly_g1_msgs/JointTargets, 29 entries, queue depth targets_depth). Bad
targets (wrong length, unknown names, NaN/inf, positions or gains outside config/robot.yaml input_ranges)
are rejected with a throttled error naming field, value and range, and counted; the previous targets are
held. Every message taken from the queue is counted (received / rejected), and the middleware's
message-lost total where it reports one; ~/input_stats (std_srvs/srv/Trigger) answers these counts as
JSON. In realtime mode, policy_lost_periods policy periods without targets log a warning (once per loss);
targets arriving after the episode ended are ignored with a throttled warning naming the end.
A second source (lockstep): an episode's targets come from the sender (header.frame_id) of its first
accepted ones; those of another sender (a second policy_node) are rejected, counted and warned about
(throttled) until the next reset. Another publisher of /joint_states (a second sim_node) is warned about.
Waiting for a policy (hold_for_policy, both modes): after every reset the robot is held at step 0 (no
physics step, no sim time; observation 0 re-sent every resend_period s) until targets answering
observation 0 arrive; then the episode starts, and the log says so. While held, and in lockstep while
missed_deadlines_warn or more deadlines in a row pass without an answer, a warning every policy_wait_warn s
says that no policy is answering (fly_g1_sim.policy_watch).
Services (request queues of depth service_depth, so a burst of concurrent calls is answered in full, one
after another): ~/reset (fly_g1_msgs/srv/Reset), ~/set_pause (std_srvs/srv/SetBool), ~/step_simulation
  (fly_g1_msgs/srv/StepSimulation: exactly N policy periods while paused, N within
  input_ranges.step_simulation.steps (else refused at once); it answers when they are done with how many it
  advanced, also when ~/set_pause or ~/reset cancels the rest, so it is served by a hidden helper node
  `_sim_node_step` on its own executor thread and never blocks the target subscription). N = 0 (lockstep)
  advances nothing and answers once the policy has answered the current observation; at step 0 it sends
  observation 0 again (every resend_period s until answered, at most wait_for_policy s), as un-pausing at
  step 0 does: a paused driver then knows call t has been made before it steps past it. With
  wait_for_subscriber set (a node name, e.g. the recorder's), observation 0 is first sent only once that
  node's subscriptions of /joint_states, /imu, /clock and /fly_g1/odom have been matched (so a recording
  started just before the sim gets step 0).
Executors: single-threaded ones (rclpy 7.1's MultiThreadedExecutor costs ~10x more per callback, rclpy
issue #1452); the physics loop runs in its own thread.
Modes: lockstep (wait for the targets answering observation t, up to lockstep_timeout, else hold the
previous ones and count a missed deadline) and realtime (50 Hz against the wall clock; logs achieved rate,
period-error p50/p99 and missed deadlines).
Perturbation (push_impulse ... obs_latency, fly_g1_sim.perturbation, docs/sweep.md): applied to every
episode (each reset); /imu and /joint_states carry the noised and delayed reading, /fly_g1/odom the truth.
Visualisation (publish_tf, fly_g1_sim.nodes.scene_publisher): /tf every call after the observation
(tf2_msgs/TFMessage, world -> pelvis and every link), latched /tf_static, /robot_description (the URDF) and
/fly_g1/terrain (visualization_msgs/MarkerArray); docs/visualisation.md.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import rclpy
from fly_g1_msgs.msg import EpisodeEvent as EpisodeEventMsg
from fly_g1_msgs.msg import JointTargets
from fly_g1_msgs.srv import Reset, StepSimulation
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool

from fly_g1_sim.bridge import (
    TOPIC_CMD_VEL,
    TOPIC_EVENTS,
    TOPIC_IMU,
    TOPIC_JOINT_STATES,
    TOPIC_ODOM,
    TOPIC_TARGETS,
    MessageError,
    TargetLimits,
    episode_event,
    fill_imu,
    fill_joint_state,
    sec_to_stamp,
    targets_from_msg,
)
from fly_g1_sim.episode import load_protocol
from fly_g1_sim.events import EpisodeEvent
from fly_g1_sim.input_ranges import InputCounters, check_int, input_ranges
from fly_g1_sim.joints import SDK_JOINT_NAMES
from fly_g1_sim.lockstep import LockstepCore, TargetsVerdict, episode_terrain, reset_problems
from fly_g1_sim.node_config import node_defaults
from fly_g1_sim.nodes.base import (
    add_parameter_rules,
    create_counted_subscription,
    create_helper_node,
    create_input_stats_service,
    declare_parameters,
    matched_by,
    run_node,
    spin_with_helper,
    usage,
    watch_publishers,
)
from fly_g1_sim.nodes.qos import LATCHED, LATCHED_LAST
from fly_g1_sim.param_rules import sim_rules
from fly_g1_sim.perturbation import perturbation_from_mapping
from fly_g1_sim.policy_watch import PolicyWatch
from fly_g1_sim.robot import subtree_mass
from fly_g1_sim.runner import Simulator
from fly_g1_sim.terrain import terrain_names
from fly_g1_sim.timing import TimingStats

NAME = "sim_node"
PARAM_HELP = {
    "mode": "realtime | lockstep",
    "terrain": "terrain instance (" + ", ".join(terrain_names()) + ")",
    "speed": "forward command [m/s] published on /cmd_vel at reset",
    "yaw_offset": "initial yaw offset [rad]",
    "seed": "terrain seed (0 = evaluation instance)",
    "hold_for_policy": "hold each episode at step 0 until a policy answers observation 0",
    "wait_for_policy": "[s] lockstep steps at step 0: re-send observation 0 until answered, at most so long",
    "resend_period": "[s] re-send observation 0 this often while waiting for a policy",
    "policy_wait_warn": "[s] warn this often while no policy answers",
    "missed_deadlines_warn": "lockstep: warn after this many missed deadlines in a row (0 = never)",
    "wait_for_subscriber": "node whose matched subscriptions observation 0 awaits (~/step_simulation 0)",
    "lockstep_timeout": "[s] wait for targets before holding the previous ones",
    "max_steps": "policy periods per episode (0 = unlimited)",
    "end_on_termination": "stop advancing when a termination rule fires",
    "exit_when_done": "shut down when the episode ends",
    "start_paused": "start paused (use ~/set_pause, ~/step_simulation)",
    "publish_odometry": "publish base ground truth on /fly_g1/odom",
    "stats_period": "[s] timing log period",
    "publisher_check_period": "[s] look for other publishers of /joint_states this often",
    "targets_depth": "queue depth (KEEP_LAST) of the /fly_g1/joint_targets subscription",
    "service_depth": "request queue depth (KEEP_LAST) of ~/reset, ~/set_pause and ~/step_simulation",
    "policy_lost_periods": "realtime: warn after this many policy periods without targets (0 = never)",
    "frame_id": "frame_id of /imu",
    "error_throttle": "[s] throttle of bad-input error logs",
    "publish_tf": "publish /tf, /tf_static, /robot_description and /fly_g1/terrain markers",
    "viewer": "open MuJoCo's viewer on the live simulation (logs and runs on without a display)",
    "push_impulse": "[N s] perturbation (every episode, docs/sweep.md): push on the pelvis (0 = none)",
    "push_direction": "[rad] push direction in the heading frame (0 forward, pi/2 left)",
    "push_time": "[s] push start after the reset (20 ms call grid)",
    "push_duration": "[s] push force duration (whole calls, at least one)",
    "payload_mass": "[kg] added to the torso body",
    "friction_scale": "factor on the terrain friction (> 0)",
    "motor_strength": "factor on every servo's kp, kd and torque limit (> 0)",
    "obs_noise_std": "Gaussian noise std in observation units on /imu and /joint_states (>= 0)",
    "obs_latency": "policy calls /imu and /joint_states lag behind the state (0 or 1)",
}


class SimNode(Node):
    """The simulated G1: a :class:`~fly_g1_sim.lockstep.LockstepCore` behind ROS topics and services.

    The physics loop runs in its own thread; every call into the core holds ``self._cond``'s lock.
    """

    def __init__(self) -> None:
        super().__init__(NAME)
        self.rules = sim_rules(node_defaults("sim", NAME))
        self.cfg = declare_parameters(self, "sim", NAME, self.rules, PARAM_HELP)
        self.lockstep = self.cfg["mode"] == "lockstep"
        perturbation = perturbation_from_mapping(self.cfg)  # ValueError naming the parameter and its range
        self.sim = Simulator(episode_terrain(self.cfg["terrain"], int(self.cfg["seed"])))
        self.period = 1.0 / self.sim.params.policy_hz
        jr = self.sim.model.jnt_range[[self.sim.model.joint(n).id for n in SDK_JOINT_NAMES]]
        self.ranges = input_ranges()
        margin = self.ranges.target_margin
        self.limits = TargetLimits(low=jr[:, 0] - margin, high=jr[:, 1] + margin, ranges=self.ranges)
        self.counters = InputCounters()
        self.counters.declare(TOPIC_TARGETS, "~/reset", "~/set_pause", "~/step_simulation")
        self._accel_adr = int(self.sim.model.sensor("base_accel").adr[0])

        self.pub_js = self.create_publisher(JointState, TOPIC_JOINT_STATES, 10)
        self.pub_imu = self.create_publisher(Imu, TOPIC_IMU, 10)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_odom = self.create_publisher(Odometry, TOPIC_ODOM, 10)
        self.pub_events = self.create_publisher(EpisodeEventMsg, TOPIC_EVENTS, LATCHED)
        self.pub_cmd = self.create_publisher(Twist, TOPIC_CMD_VEL, LATCHED_LAST)
        create_counted_subscription(
            self,
            JointTargets,
            TOPIC_TARGETS,
            self._on_targets,
            int(self.cfg["targets_depth"]),
            self.counters,
        )
        requests = QoSProfile(depth=int(self.cfg["service_depth"]), reliability=ReliabilityPolicy.RELIABLE)
        self.create_service(Reset, "~/reset", self._srv_reset, qos_profile=requests)
        self.create_service(SetBool, "~/set_pause", self._srv_pause, qos_profile=requests)
        create_input_stats_service(self, self.counters)
        self.step_node = create_helper_node(self, "step")
        self.step_node.create_service(
            StepSimulation,
            self.get_fully_qualified_name() + "/step_simulation",
            self._srv_step,
            qos_profile=requests,
        )
        self._init_scene()

        self._cond = threading.Condition(threading.Lock())
        self._stop = False
        self.rejected = 0
        self.stats = TimingStats(self.period)
        self.core = LockstepCore(
            self.sim,
            load_protocol(),
            self,
            lockstep=self.lockstep,
            max_steps=int(self.cfg["max_steps"]),
            end_on_termination=bool(self.cfg["end_on_termination"]),
            paused=bool(self.cfg["start_paused"]),
            perturbation=perturbation,
            hold_for_policy=bool(self.cfg["hold_for_policy"]),
        )
        self.watch = PolicyWatch(float(self.cfg["policy_wait_warn"]), int(self.cfg["missed_deadlines_warn"]))
        self._last_resend = 0.0
        with self._cond:
            self.core.reset(
                episode_terrain(self.cfg["terrain"], int(self.cfg["seed"])),
                float(self.cfg["speed"]),
                float(self.cfg["yaw_offset"]),
                int(self.cfg["seed"]),
            )
        self.get_logger().info(
            f"sim_node ready: mode={self.cfg['mode']} terrain={self.sim.terrain.name} "
            f"speed={self.core.speed} yaw={self.core.yaw_offset} mass={subtree_mass(self.sim.model):.3f} kg "
            f"paused={self.core.paused} perturbation={perturbation.describe()}"
        )
        add_parameter_rules(self, self.rules, self._apply_parameter)
        watch_publishers(self, TOPIC_JOINT_STATES, float(self.cfg["publisher_check_period"]))
        self._thread = threading.Thread(target=self._loop, name="sim_loop", daemon=True)
        self._thread.start()

    def _apply_parameter(self, name: str, value: object) -> str | None:
        """Put a changed (checked, not read-only) parameter in force: from the next period or log on;
        max_steps and end_on_termination in the running episode, hold_for_policy from the next reset
        (false releases a held episode at once)."""
        with self._cond:
            self.cfg[name] = value
            core = self.core
            if name == "max_steps":
                core.max_steps = int(value)
            elif name == "end_on_termination":
                core.end_on_termination = bool(value)
            elif name == "hold_for_policy":
                core.hold_for_policy = bool(value)
                core.started = core.started or not value
            elif name in ("policy_wait_warn", "missed_deadlines_warn"):
                self.watch = PolicyWatch(
                    float(self.cfg["policy_wait_warn"]), int(self.cfg["missed_deadlines_warn"])
                )
            self._cond.notify_all()
        return None

    # ------------------------------------------------------------------ outputs of the core
    def event(self, kind: EpisodeEvent, reason: str) -> None:
        core = self.core
        ev = episode_event(
            EpisodeEventMsg, kind, reason, self.sim.terrain.name, core.speed, core.yaw_offset, core.seed,
            core.step, self.sim.time,
        )  # fmt: skip
        self.pub_events.publish(ev)

    def command(self, speed: float) -> None:
        cmd = Twist()
        cmd.linear.x = float(speed)
        self.pub_cmd.publish(cmd)

    def observation(self) -> None:
        reading = self.sim.sensed().reading  # the episode's noise and latency; odometry stays ground truth
        t = self.sim.time
        js = JointState()
        sec_to_stamp(t, js.header.stamp)
        fill_joint_state(js, reading, self.sim.data.actuator_force)
        imu = Imu()
        imu.header.stamp = js.header.stamp
        accel = self.sim.data.sensordata[self._accel_adr : self._accel_adr + 3]
        fill_imu(imu, reading, accel, self.cfg["frame_id"])
        clock = Clock()
        clock.clock = js.header.stamp
        self.pub_clock.publish(clock)
        if self.cfg["publish_odometry"]:
            self.pub_odom.publish(self._odometry(js.header.stamp))
        self.pub_imu.publish(imu)
        self.pub_js.publish(js)
        self._publish_scene_tf(js.header.stamp)

    def _odometry(self, stamp) -> Odometry:
        """Base ground truth: pose in the world, twist in the body frame."""
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id, odom.child_frame_id = "world", self.cfg["frame_id"]
        p, q = self.sim.base_pos(), self.sim.base_quat()
        pose = odom.pose.pose
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
        pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = (float(v) for v in q)
        v_body = _rotate_inverse(q, self.sim.base_lin_vel())
        w = self.sim.base_ang_vel()
        tw = odom.twist.twist
        tw.linear.x, tw.linear.y, tw.linear.z = (float(v) for v in v_body)
        tw.angular.x, tw.angular.y, tw.angular.z = (float(v) for v in w)
        return odom

    def terrain(self) -> None:
        if self.scene is not None:
            self.scene.publish_terrain(self.sim.terrain)
        if self.viewer is not None:
            self.viewer.use_terrain(self.sim.terrain)

    # ------------------------------------------------------------------ callbacks
    def _on_targets(self, msg: JointTargets) -> None:
        self.counters.received(TOPIC_TARGETS)
        try:
            q, kp, kd = targets_from_msg(msg, self.limits)
        except (MessageError, ValueError, TypeError) as exc:
            count = self.counters.rejected(TOPIC_TARGETS)
            with self._cond:
                self.rejected = count
            self.get_logger().error(
                f"rejected joint targets ({count} so far): {exc}; holding the previous targets",
                throttle_duration_sec=float(self.cfg["error_throttle"]),
            )
            return
        with self._cond:
            stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            verdict = self.core.on_targets(int(msg.step), stamp, q, kp, kd, msg.header.frame_id)
            if verdict is TargetsVerdict.FOREIGN:
                self.counters.rejected(TOPIC_TARGETS)
                self.get_logger().warning(
                    f"rejected joint targets from a second source '{msg.header.frame_id}' "
                    f"({self.core.foreign} so far): this episode's targets come from '{self.core.source}' "
                    f"({self.count_publishers(TOPIC_TARGETS)} publishers of {TOPIC_TARGETS}; ~/reset "
                    "lets the next episode's first answer choose)",
                    throttle_duration_sec=max(1.0, float(self.cfg["error_throttle"])),
                )
                return
            if verdict is TargetsVerdict.OVER:
                self.get_logger().warning(
                    f"episode is over ({self.core.end_text}): targets ignored; call ~/reset to start one",
                    throttle_duration_sec=max(5.0, float(self.cfg["error_throttle"])),
                )
                return
            if verdict is TargetsVerdict.STALE:
                return
            if verdict is TargetsVerdict.RESUMED:
                self.get_logger().info(f"joint targets arrive again at step {self.core.step}")
            if verdict is TargetsVerdict.STARTED:
                self.watch.released()
                self.get_logger().info(
                    f"policy answered observation 0 ({self.count_publishers(TOPIC_TARGETS)} publisher(s) of "
                    f"{TOPIC_TARGETS}): the episode starts ({self.cfg['mode']})"
                )
            self._cond.notify_all()

    def _srv_reset(self, req: Reset.Request, res: Reset.Response) -> Reset.Response:
        self.counters.received("~/reset")
        terrain = req.terrain or self.sim.terrain.name
        problems = reset_problems(terrain, req.speed, req.yaw_offset, self.ranges)
        if problems:
            self.counters.rejected("~/reset")
            res.success, res.message = False, "; ".join(problems) + "; nothing changed"
            self.get_logger().warning(f"reset refused: {res.message}")
            return res
        with self._cond:
            seed = int(req.seed)
            self.core.reset(episode_terrain(terrain, seed), float(req.speed), float(req.yaw_offset), seed)
            self._cond.notify_all()
        res.success = True
        res.message = (
            f"reset: terrain={self.sim.terrain.name} speed={req.speed} "
            f"yaw_offset={req.yaw_offset} seed={req.seed}"
        )
        return res

    def _srv_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.counters.received("~/set_pause")
        with self._cond:
            self.core.set_pause(bool(req.data))
            self._cond.notify_all()
        res.success, res.message = True, "paused" if req.data else "running"
        return res

    def _srv_step(self, req: StepSimulation.Request, res: StepSimulation.Response) -> StepSimulation.Response:
        self.counters.received("~/step_simulation")
        try:
            steps = check_int("steps", int(req.steps), self.ranges.step_steps)
        except MessageError as exc:
            self.counters.rejected("~/step_simulation")
            res.success, res.message = False, f"{exc}; nothing advanced (at step {self.core.step})"
            self.get_logger().warning(f"step_simulation refused: {res.message}")
            return res
        with self._cond:
            refusal = self.core.step_refusal()
            if refusal is not None:
                res.success, res.message = False, refusal
                return res
            if steps == 0:
                return self._await_answer_locked(res)
            return self._step_locked(steps, res)

    def _step_locked(self, steps: int, res: StepSimulation.Response) -> StepSimulation.Response:
        """Advance ``steps`` periods (lock held, released while waiting) and say how many were done.

        A ~/set_pause or ~/reset call meanwhile cancels what is left, the end of the episode stops it; the
        wait is bounded by lockstep_timeout + 1 s per step (+ 10 s)."""
        request = self.core.begin_steps(steps)
        self._cond.notify_all()
        per_step = self.period + (float(self.cfg["lockstep_timeout"]) if self.lockstep else 0)
        self._cond.wait_for(
            lambda: self.core.steps_settled(request) or self._stop,
            timeout=10.0 + float(self.cfg["wait_for_policy"]) + steps * (per_step + 1.0),
        )
        res.success, res.message = self.core.finish_steps(request)
        return res

    def _await_answer_locked(self, res: StepSimulation.Response) -> StepSimulation.Response:
        """~/step_simulation with steps = 0: wait (lock held) until the current observation is answered.

        At step 0 the observation is always sent again, now and every resend_period s until that is answered
        (the one published at reset went out before late subscribers, e.g. a recorder, matched, and a policy
        may already have answered it; the policy resets on every t = 0 observation, so a repeated call 0 is
        the same call), as un-pausing at step 0 does. At t > 0 nothing is re-sent: a second observation t
        would be a second call t."""
        if not self.lockstep:
            res.success, res.message = False, "steps = 0 (wait for the answer) needs mode lockstep"
            return res
        core = self.core
        deadline = time.monotonic() + float(self.cfg["wait_for_policy"])
        if core.step == 0:
            if not self._await_subscriber_locked(deadline):
                res.success = False
                who = self.cfg["wait_for_subscriber"]
                res.message = f"at step 0: {who} did not subscribe to every observation topic within the wait"
                return res
            core.answer = None  # wait for an answer to the observation sent now
        while True:
            if core.answered():
                res.success, res.message = True, f"at step {core.step}, answered"
                return res
            left = deadline - time.monotonic()
            if left <= 0 or self._stop or not core.paused:
                res.success = False
                res.message = f"at step {core.step}: no answer to the observation within the wait"
                return res
            if core.step == 0:
                core.publish_observation()
            want = (core.step, core.obs_stamp)
            self._cond.wait_for(
                lambda w=want: core.answer == w or self._stop or not core.paused,
                timeout=min(float(self.cfg["resend_period"]), left),
            )

    def _await_subscriber_locked(self, deadline: float) -> bool:
        """Wait (lock held, released while waiting) until node ``wait_for_subscriber`` has matched
        subscriptions of every volatile observation topic; True at once when the parameter is empty."""
        name = str(self.cfg["wait_for_subscriber"])
        if not name:
            return True
        pubs = [self.pub_js, self.pub_imu, self.pub_clock] + (
            [self.pub_odom] if self.cfg["publish_odometry"] else []
        )
        while not all(matched_by(self, p, name) for p in pubs):
            if time.monotonic() >= deadline or self._stop or not self.core.paused:
                return False
            self._cond.wait(0.05)
        return True

    # ------------------------------------------------------------------ visualisation
    def _init_scene(self) -> None:
        """/tf, /tf_static, /robot_description, terrain markers (fly_g1_sim.nodes.scene_publisher) and
        MuJoCo's viewer (fly_g1_sim.viewer)."""
        from fly_g1_sim.nodes.scene_publisher import ScenePublisher
        from fly_g1_sim.viewer import ViewerSlot

        self.scene = ScenePublisher(self) if self.cfg["publish_tf"] else None
        self.viewer = ViewerSlot(self.get_logger().info) if self.cfg["viewer"] else None

    def _publish_scene_tf(self, stamp) -> None:
        """After the observation, so the policy's answer is never delayed by it."""
        if self.scene is not None:
            self.scene.publish_tf(self.sim.data.qpos, stamp)
        if self.viewer is not None:
            self.viewer.show(self.sim.data.qpos, self.sim.time)

    # ------------------------------------------------------------------ loop
    def _loop(self) -> None:
        next_tick = time.perf_counter()
        last_stats = time.monotonic()
        while not self._stop and rclpy.ok(context=self.context):
            with self._cond:
                if not self.core.running():
                    if self.core.held():
                        self._hold_locked()
                    else:
                        self.watch.released()
                    self._cond.wait(0.05)
                    next_tick = time.perf_counter()
                    continue
            try:
                next_tick = self._tick(next_tick)
            except Exception:  # Ctrl-C shuts the context down under the loop
                if self._stop or not rclpy.ok(context=self.context):
                    return
                raise
            if time.monotonic() - last_stats >= float(self.cfg["stats_period"]):
                last_stats = time.monotonic()
                self.get_logger().info(
                    f"{self.cfg['mode']}: step {self.core.step}, {self.stats.line()}, "
                    f"rejected targets {self.rejected}, stale answers {self.core.stale}, targets of a "
                    f"second source {self.core.foreign}; inputs: "
                    f"{self.counters.line()}"
                )

    def _hold_locked(self) -> None:
        """The episode is held at step 0 for its policy: re-send observation 0 every resend_period s (a
        policy that matched after the reset never got it) and warn every policy_wait_warn s."""
        now = time.monotonic()
        if now - self._last_resend >= float(self.cfg["resend_period"]):
            self._last_resend = now
            self.core.publish_observation()
        held = self.watch.held(now)
        if held is not None:
            self.get_logger().warning(
                f"no policy has answered observation 0 for {held:.1f} s: holding the robot at step 0 "
                f"({self.count_publishers(TOPIC_TARGETS)} publisher(s) of {TOPIC_TARGETS}); start one, "
                "e.g. ros2 run fly_g1_sim policy_node"
            )

    def _tick(self, next_tick: float) -> float:
        """One loop iteration: a lockstep exchange, or one realtime period on the wall clock
        (``next_tick``: its due time, perf_counter [s]); returns the next period's due time."""
        if self.lockstep:
            self._advance_lockstep()
            return next_tick
        next_tick += self.period
        delay = next_tick - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        elif delay < -self.period:
            self.stats.miss()
            next_tick = time.perf_counter()
        self.stats.tick(time.perf_counter())
        with self._cond:
            self._advance_locked()
            self._check_policy_locked()
        return next_tick

    def _check_policy_locked(self) -> None:
        """Realtime: warn once when policy_lost_periods periods have passed without accepted targets."""
        n = int(self.cfg["policy_lost_periods"])
        since = self.core.lost_policy(n)
        if since is None:
            return
        self.get_logger().warning(
            f"no joint targets for {since} policy periods "
            f"({n * self.period:.2f} s) at step {self.core.step}: policy lost? holding the last targets"
        )

    def _advance_lockstep(self) -> None:
        core = self.core
        with self._cond:
            if core.done:
                self._cond.wait(0.05)
                return
            if core.step == 0:
                # Discovery takes ~1-2 s and messages sent before a policy has matched are lost, so
                # the first observation is re-sent every resend_period s until it is answered (at most
                # wait_for_policy seconds); the policy resets on every t = 0 observation.
                deadline = time.monotonic() + float(self.cfg["wait_for_policy"])
                want0 = (0, core.obs_stamp)
                resend = float(self.cfg["resend_period"])
                while core.answer != want0 and time.monotonic() < deadline and not self._stop:
                    if self._cond.wait_for(lambda w=want0: core.answer == w or self._stop, timeout=resend):
                        break
                    if core.step != 0:
                        return  # a reset or step happened meanwhile
                    core.publish_observation()
                    want0 = (0, core.obs_stamp)
                if self._stop:
                    return
            want = (core.step, core.obs_stamp)
            ok = self._cond.wait_for(
                lambda: core.answer == want or self._stop, timeout=float(self.cfg["lockstep_timeout"])
            )
            if self._stop:
                return
            if not ok:
                self.stats.miss()
            missed = self.watch.deadline(ok, time.monotonic())
            if missed is not None:
                self.get_logger().warning(
                    f"no policy is answering: {missed} deadlines in a row missed "
                    f"({float(self.cfg['lockstep_timeout']):g} s each) at step {core.step}, holding the "
                    f"previous targets ({self.count_publishers(TOPIC_TARGETS)} publisher(s) of "
                    f"{TOPIC_TARGETS})"
                )
            self.stats.tick(time.perf_counter())
            self._advance_locked()

    def _advance_locked(self) -> None:
        """One policy period under the lock; logs the end of the episode (and exits, with exit_when_done)."""
        ending = self.core.advance()
        self._cond.notify_all()  # ~/step_simulation waits on the step count
        if ending is None:
            return
        self.get_logger().info(
            f"episode over at step {self.core.step} (t={self.sim.time:.2f} s): "
            f"{ending}; {self.stats.line()}; call ~/reset for a new one"
        )
        if self.cfg["exit_when_done"]:
            threading.Thread(target=self._exit_soon, daemon=True).start()

    def _exit_soon(self) -> None:
        time.sleep(1.0)  # let subscribers (recorder, policy) receive the final messages
        self._stop = True
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout=5.0)  # the loop must stop publishing before the context goes
        self.context.try_shutdown()

    def destroy_node(self) -> None:
        self._stop = True
        with self._cond:
            self._cond.notify_all()
        if getattr(self, "_thread", None) is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self.step_node.destroy_node()
        if getattr(self, "viewer", None) is not None:
            self.viewer.close()
        super().destroy_node()


def _rotate_inverse(quat_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate world vector ``v`` into the body frame of ``quat_wxyz`` (body -> world)."""
    import mujoco

    out = np.empty(3)
    inv = np.array([quat_wxyz[0], -quat_wxyz[1], -quat_wxyz[2], -quat_wxyz[3]])
    mujoco.mju_rotVecQuat(out, v, inv)
    return out


def spin(node: SimNode) -> None:
    """Spin ``node`` here and its helper node ``step_node`` in a second thread."""
    spin_with_helper(node, node.step_node, "step_service")


def main(args: list[str] | None = None) -> int:
    """``ros2 run fly_g1_sim sim_node``: ``args`` is the command line (default ``sys.argv``)."""
    return run_node(
        NAME,
        SimNode,
        lambda: usage(NAME, __doc__.split("\n\n")[0], "sim", NAME, PARAM_HELP),
        args,
        spin=spin,
    )
