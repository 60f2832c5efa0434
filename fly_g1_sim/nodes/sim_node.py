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
Services: ~/reset (fly_g1_msgs/srv/Reset), ~/set_pause (std_srvs/srv/SetBool), ~/step_simulation
  (fly_g1_msgs/srv/StepSimulation: exactly N policy periods while paused, N within
  input_ranges.step_simulation.steps (else refused at once); it answers when they are done with how many it
  advanced, also when ~/set_pause or ~/reset cancels the rest, so it is served by a hidden helper node
  `_sim_node_step` on its own executor thread and never blocks the target subscription). N = 0 (lockstep)
  advances nothing and answers once the policy has answered the current observation; at step 0 it sends
  observation 0 again (every 0.5 s until answered, at most wait_for_policy s), as un-pausing at step 0 does:
  a paused driver then knows call t has been made before it steps past it. With wait_for_subscriber set (a
  node name, e.g. the recorder's), observation 0 is first sent only once that node's subscriptions of
  /joint_states, /imu, /clock and /fly_g1/odom have been matched (so a recording started just before the sim
  gets step 0).
Executors: single-threaded ones (rclpy 7.1's MultiThreadedExecutor costs ~10x more per callback, rclpy
issue #1452); the physics loop runs in its own thread.
Modes: lockstep (wait for the targets answering observation t, up to lockstep_timeout, else hold the
previous ones and count a missed deadline) and realtime (50 Hz against the wall clock; logs achieved rate,
period-error p50/p99 and missed deadlines).
Visualisation (publish_tf, fly_g1_sim.nodes.scene_publisher): /tf every call after the observation
(tf2_msgs/TFMessage, world -> pelvis and every link), latched /tf_static, /robot_description (the URDF) and
/fly_g1/terrain (visualization_msgs/MarkerArray); docs/visualisation.md.
"""

from __future__ import annotations

import threading
import time

import numpy as np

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
from fly_g1_sim.input_ranges import InputCounters, check, check_int, input_ranges
from fly_g1_sim.interface import targets_from_action15
from fly_g1_sim.nodes.base import (
    create_counted_subscription,
    create_helper_node,
    declare_parameters,
    matched_by,
    run_node,
    spin_with_helper,
    usage,
)
from fly_g1_sim.runner import Simulator
from fly_g1_sim.terrain import make_terrain, terrain_names
from fly_g1_sim.timing import TimingStats

NAME = "sim_node"
PARAM_HELP = {
    "mode": "realtime | lockstep",
    "terrain": "terrain instance (" + ", ".join(terrain_names()) + ")",
    "speed": "forward command [m/s] published on /cmd_vel at reset",
    "yaw_offset": "initial yaw offset [rad]",
    "seed": "terrain seed (0 = evaluation instance)",
    "wait_for_policy": "[s] lockstep: re-send observation 0 until a policy answers, at most this long",
    "wait_for_subscriber": "node whose matched subscriptions observation 0 awaits (~/step_simulation 0)",
    "lockstep_timeout": "[s] wait for targets before holding the previous ones",
    "max_steps": "policy periods per episode (0 = unlimited)",
    "end_on_termination": "stop advancing when a termination rule fires",
    "exit_when_done": "shut down when the episode ends",
    "start_paused": "start paused (use ~/set_pause, ~/step_simulation)",
    "publish_odometry": "publish base ground truth on /fly_g1/odom",
    "stats_period": "[s] timing log period",
    "targets_depth": "queue depth (KEEP_LAST) of the /fly_g1/joint_targets subscription",
    "policy_lost_periods": "realtime: warn after this many policy periods without targets (0 = never)",
    "frame_id": "frame_id of /imu",
    "error_throttle": "[s] throttle of bad-input error logs",
    "publish_tf": "publish /tf, /tf_static, /robot_description and /fly_g1/terrain markers",
    "viewer": "open MuJoCo's viewer on the live simulation (logs and runs on without a display)",
}


def make_node():
    import rclpy
    from fly_g1_msgs.msg import EpisodeEvent, JointTargets
    from fly_g1_msgs.srv import Reset, StepSimulation
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState
    from std_srvs.srv import SetBool, Trigger

    latched = QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )

    class SimNode(Node):
        def __init__(self) -> None:
            super().__init__(NAME)
            self.cfg = declare_parameters(self, "sim", NAME)
            if self.cfg["mode"] not in ("realtime", "lockstep"):
                raise ValueError(f"parameter mode must be 'realtime' or 'lockstep', got '{self.cfg['mode']}'")
            self.protocol = load_protocol()
            self.sim = Simulator(self._terrain(self.cfg["terrain"], int(self.cfg["seed"])))
            self.period = 1.0 / self.sim.params.policy_hz
            jr = self.sim.model.jnt_range[[self.sim.model.joint(n).id for n in self._joint_names()]]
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
            self.pub_events = self.create_publisher(EpisodeEvent, TOPIC_EVENTS, latched)
            self.pub_cmd = self.create_publisher(
                Twist,
                TOPIC_CMD_VEL,
                QoSProfile(
                    depth=1,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                ),
            )
            self.sub_targets = create_counted_subscription(
                self,
                JointTargets,
                TOPIC_TARGETS,
                self._on_targets,
                int(self.cfg["targets_depth"]),
                self.counters,
            )
            self.create_service(Reset, "~/reset", self._srv_reset)
            self.create_service(SetBool, "~/set_pause", self._srv_pause)
            self.create_service(Trigger, "~/input_stats", self._srv_stats)
            self.step_node = create_helper_node(self, "step")
            self.step_node.create_service(
                StepSimulation, self.get_fully_qualified_name() + "/step_simulation", self._srv_step
            )
            self._msgs = (JointState, Imu, Clock, Odometry, EpisodeEvent, Twist)
            self._init_scene()

            self._lock = threading.Lock()
            self._cond = threading.Condition(self._lock)
            self._paused = bool(self.cfg["start_paused"])
            self._pending_steps = 0
            self._step_serial = 0  # bumped by each ~/step_simulation, ~/set_pause and ~/reset
            self._end_text = ""  # why the episode ended (empty while it runs)
            self._periods = 0  # policy periods advanced since start (never reset; ~/step_simulation reports)
            self._last_targets_at = 0  # self._periods when targets were last accepted
            self._policy_lost = False
            self._stop = False
            self.rejected = 0
            self.stale = 0
            self.stats = TimingStats(self.period)
            self._reset_locked(
                self.cfg["terrain"],
                float(self.cfg["speed"]),
                float(self.cfg["yaw_offset"]),
                int(self.cfg["seed"]),
            )
            self.get_logger().info(
                f"sim_node ready: mode={self.cfg['mode']} terrain={self.sim.terrain.name} "
                f"speed={self.speed} yaw={self.yaw_offset} mass={self._mass():.3f} kg paused={self._paused}"
            )
            self._thread = threading.Thread(target=self._loop, name="sim_loop", daemon=True)
            self._thread.start()

        # ------------------------------------------------------------------ helpers
        @staticmethod
        def _joint_names():
            from fly_g1_sim.joints import SDK_JOINT_NAMES

            return SDK_JOINT_NAMES

        def _mass(self) -> float:
            from fly_g1_sim.robot import subtree_mass

            return subtree_mass(self.sim.model)

        @staticmethod
        def _terrain(name: str, seed: int):
            if name not in terrain_names():
                raise ValueError(f"unknown terrain '{name}' (known: {', '.join(terrain_names())})")
            return make_terrain(name, seed or None)

        def _event(self, kind: int, reason: str) -> None:
            ev = episode_event(
                self._msgs[4], kind, reason, self.sim.terrain.name, self.speed, self.yaw_offset, self.seed,
                self.step, self.sim.time,
            )  # fmt: skip
            self.pub_events.publish(ev)

        def _reset_locked(self, terrain: str, speed: float, yaw: float, seed: int) -> None:
            self.sim.reset(self._terrain(terrain, seed), speed=speed, yaw=yaw, seed=seed)
            self.sim.set_gains()
            self.speed, self.yaw_offset, self.seed = speed, yaw, seed
            self.step = 0
            self.done = False
            self._end_text = ""
            self._pending_steps = 0  # a reset cancels what a ~/step_simulation call has left
            self._step_serial += 1
            self._last_targets_at = self._periods
            self._policy_lost = False
            self.terminated = False
            self.start_x = float(self.sim.base_pos()[0])
            self.targets = targets_from_action15(np.zeros(15))  # spawn targets until a policy answers
            self._answer = None
            Twist = self._msgs[5]
            cmd = Twist()
            cmd.linear.x = float(speed)
            self.pub_cmd.publish(cmd)
            self._event(0, f"terrain={self.sim.terrain.name} speed={speed} yaw_offset={yaw} seed={seed}")
            self._publish_observation()
            self._publish_scene_terrain()

        def _publish_observation(self) -> None:
            JointState, Imu, Clock, Odometry = self._msgs[:4]
            reading = self.sim.sensors()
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
            self.obs_stamp = (js.header.stamp.sec, js.header.stamp.nanosec)
            self.pub_clock.publish(clock)
            if self.cfg["publish_odometry"]:
                odom = Odometry()
                odom.header.stamp = js.header.stamp
                odom.header.frame_id, odom.child_frame_id = "world", self.cfg["frame_id"]
                p, q = self.sim.base_pos(), self.sim.base_quat()
                pose = odom.pose.pose
                pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
                pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = (
                    float(v) for v in q
                )
                v_body = _rotate_inverse(q, self.sim.base_lin_vel())
                w = self.sim.base_ang_vel()
                tw = odom.twist.twist
                tw.linear.x, tw.linear.y, tw.linear.z = (float(v) for v in v_body)
                tw.angular.x, tw.angular.y, tw.angular.z = (float(v) for v in w)
                self.pub_odom.publish(odom)
            self.pub_imu.publish(imu)
            self.pub_js.publish(js)
            self._publish_scene_tf(js.header.stamp)

        # ------------------------------------------------------------------ callbacks
        def _on_targets(self, msg) -> None:
            self.counters.received(TOPIC_TARGETS)
            try:
                q, kp, kd = targets_from_msg(msg, self.limits)
            except (MessageError, ValueError, TypeError) as exc:
                count = self.counters.rejected(TOPIC_TARGETS)
                with self._lock:
                    self.rejected = count
                self.get_logger().error(
                    f"rejected joint targets ({count} so far): {exc}; holding the previous targets",
                    throttle_duration_sec=float(self.cfg["error_throttle"]),
                )
                return
            with self._cond:
                if self.done:
                    self.get_logger().warning(
                        f"episode is over ({self._end_text}): targets ignored; call ~/reset to start one",
                        throttle_duration_sec=max(5.0, float(self.cfg["error_throttle"])),
                    )
                    return
                answer = (int(msg.step), (msg.header.stamp.sec, msg.header.stamp.nanosec))
                if self.cfg["mode"] == "lockstep" and answer != (self.step, self.obs_stamp):
                    self.stale += 1  # an answer to an earlier observation (e.g. a re-sent step 0)
                    return
                self.targets = q
                if kp is not None or kd is not None:
                    self.sim.set_gains(kp, kd)
                self._answer = answer
                self._last_targets_at = self._periods
                if self._policy_lost:
                    self._policy_lost = False
                    self.get_logger().info(f"joint targets arrive again at step {self.step}")
                self._cond.notify_all()

        def _srv_reset(self, req, res):
            self.counters.received("~/reset")
            problems = []
            terrain = req.terrain or self.sim.terrain.name
            if terrain not in terrain_names():
                problems.append(f"unknown terrain '{terrain}' (known: {', '.join(terrain_names())})")
            for name, value, rng in (
                ("speed", req.speed, self.ranges.reset_speed),
                ("yaw_offset", req.yaw_offset, self.ranges.reset_yaw_offset),
            ):
                try:
                    check(name, value, rng)
                except MessageError as exc:
                    problems.append(str(exc))
            if problems:
                self.counters.rejected("~/reset")
                res.success, res.message = False, "; ".join(problems) + "; nothing changed"
                self.get_logger().warning(f"reset refused: {res.message}")
                return res
            with self._cond:
                self._reset_locked(terrain, float(req.speed), float(req.yaw_offset), int(req.seed))
                self._cond.notify_all()
            res.success = True
            res.message = (
                f"reset: terrain={self.sim.terrain.name} speed={req.speed} "
                f"yaw_offset={req.yaw_offset} seed={req.seed}"
            )
            return res

        def _srv_stats(self, _req, res):
            res.success, res.message = True, self.counters.to_json()
            return res

        def _srv_pause(self, req, res):
            self.counters.received("~/set_pause")
            with self._cond:
                was_paused = self._paused
                self._paused = bool(req.data)
                self._pending_steps = 0  # cancels what a ~/step_simulation call has left
                self._step_serial += 1
                if was_paused and not self._paused and self.step == 0 and not self.done:
                    # the spawn state was published at reset, before late subscribers (a recorder) matched:
                    # publish it again so every record of the episode starts at step 0
                    self._publish_observation()
                self._cond.notify_all()
            res.success, res.message = True, "paused" if req.data else "running"
            return res

        def _srv_step(self, req, res):
            self.counters.received("~/step_simulation")
            try:
                steps = check_int("steps", int(req.steps), self.ranges.step_steps)
            except MessageError as exc:
                self.counters.rejected("~/step_simulation")
                res.success, res.message = False, f"{exc}; nothing advanced (at step {self.step})"
                self.get_logger().warning(f"step_simulation refused: {res.message}")
                return res
            with self._cond:
                if not self._paused:
                    res.success, res.message = False, "not paused: call ~/set_pause {data: true} first"
                    return res
                if self.done:
                    res.success, res.message = (
                        False,
                        f"episode is over ({self._end_text}): call ~/reset first",
                    )
                    return res
                if steps == 0:
                    return self._await_answer_locked(res)
                return self._step_locked(steps, res)

        def _step_locked(self, steps: int, res):
            """Advance ``steps`` periods (lock held, released while waiting) and say how many were done.

            A ~/set_pause or ~/reset call meanwhile cancels what is left (pending steps = 0), the end of the
            episode stops it; the wait is bounded by lockstep_timeout + 1 s per step (+ 10 s)."""
            start, serial = self._periods, self._step_serial + 1
            self._step_serial = serial
            self._pending_steps = steps
            self._cond.notify_all()
            per_step = self.period + (
                float(self.cfg["lockstep_timeout"]) if self.cfg["mode"] == "lockstep" else 0
            )
            self._cond.wait_for(
                lambda: self._pending_steps == 0 or self._step_serial != serial or self.done or self._stop,
                timeout=10.0 + float(self.cfg["wait_for_policy"]) + steps * (per_step + 1.0),
            )
            done = self._periods - start
            if self._step_serial == serial and self._pending_steps:
                self._pending_steps = 0  # never leave steps running after the answer
            res.success = done == steps
            why = ""
            if not res.success:
                why = f" ({self._end_text})" if self.done else " (cancelled by ~/set_pause or ~/reset)"
            res.message = f"advanced {done} of {steps} steps, at step {self.step}{why}"
            return res

        def _await_answer_locked(self, res):
            """~/step_simulation with steps = 0: wait (lock held) until the current observation is answered.

            At step 0 the observation is always sent again, now and every 0.5 s until that is answered (the
            one published at reset went out before late subscribers, e.g. a recorder, matched, and a policy
            may already have answered it; the policy resets on every t = 0 observation, so a repeated call 0
            is the same call), as un-pausing at step 0 does. At t > 0 nothing is re-sent: a second
            observation t would be a second call t."""
            if self.cfg["mode"] != "lockstep":
                res.success, res.message = False, "steps = 0 (wait for the answer) needs mode lockstep"
                return res
            deadline = time.monotonic() + float(self.cfg["wait_for_policy"])
            if self.step == 0:
                if not self._await_subscriber_locked(deadline):
                    res.success = False
                    who = self.cfg["wait_for_subscriber"]
                    res.message = (
                        f"at step 0: {who} did not subscribe to every observation topic within the wait"
                    )
                    return res
                self._answer = None  # wait for an answer to the observation sent now
            while True:
                if self._answer == (self.step, self.obs_stamp):
                    res.success, res.message = True, f"at step {self.step}, answered"
                    return res
                left = deadline - time.monotonic()
                if left <= 0 or self._stop or not self._paused:
                    res.success = False
                    res.message = f"at step {self.step}: no answer to the observation within the wait"
                    return res
                if self.step == 0:
                    self._publish_observation()
                want = (self.step, self.obs_stamp)
                self._cond.wait_for(
                    lambda w=want: self._answer == w or self._stop or not self._paused, timeout=min(0.5, left)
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
                if time.monotonic() >= deadline or self._stop or not self._paused:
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

        def _publish_scene_terrain(self) -> None:
            if self.scene is not None:
                self.scene.publish_terrain(self.sim.terrain)
            if self.viewer is not None:
                self.viewer.use_terrain(self.sim.terrain)

        def _publish_scene_tf(self, stamp) -> None:
            """After the observation, so the policy's answer is never delayed by it."""
            if self.scene is not None:
                self.scene.publish_tf(self.sim.data.qpos, stamp)
            if self.viewer is not None:
                self.viewer.show(self.sim.data.qpos, self.sim.time)

        def _close_scene(self) -> None:
            if getattr(self, "viewer", None) is not None:
                self.viewer.close()

        # ------------------------------------------------------------------ loop
        def _loop(self) -> None:
            lockstep = self.cfg["mode"] == "lockstep"
            self._next_tick = time.perf_counter()
            last_stats = time.monotonic()
            while not self._stop and rclpy.ok(context=self.context):
                with self._cond:
                    if self._paused and self._pending_steps == 0:
                        self._cond.wait(0.05)
                        self._next_tick = time.perf_counter()
                        continue
                try:
                    self._tick(lockstep)
                except Exception:  # Ctrl-C shuts the context down under the loop
                    if self._stop or not rclpy.ok(context=self.context):
                        return
                    raise
                if time.monotonic() - last_stats >= float(self.cfg["stats_period"]):
                    last_stats = time.monotonic()
                    self.get_logger().info(
                        f"{self.cfg['mode']}: step {self.step}, {self.stats.line()}, "
                        f"rejected targets {self.rejected}, stale answers {self.stale}; inputs: "
                        f"{self.counters.line()}"
                    )

        def _tick(self, lockstep: bool) -> None:
            """One loop iteration: a lockstep exchange, or one realtime period on the wall clock."""
            if lockstep:
                self._advance_lockstep()
                return
            self._next_tick += self.period
            delay = self._next_tick - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            elif delay < -self.period:
                self.stats.miss()
                self._next_tick = time.perf_counter()
            self.stats.tick(time.perf_counter())
            with self._cond:
                self._advance_locked()
                self._check_policy_locked()

        def _check_policy_locked(self) -> None:
            """Realtime: warn once when policy_lost_periods periods have passed without accepted targets."""
            n = int(self.cfg["policy_lost_periods"])
            if n <= 0 or self.done or self._policy_lost or self._periods - self._last_targets_at < n:
                return
            self._policy_lost = True
            self.get_logger().warning(
                f"no joint targets for {self._periods - self._last_targets_at} policy periods "
                f"({n * self.period:.2f} s) at step {self.step}: policy lost? holding the last targets"
            )

        def _advance_lockstep(self) -> None:
            with self._cond:
                if self.done:
                    self._cond.wait(0.05)
                    return
                if self.step == 0:
                    # Discovery takes ~1-2 s and messages sent before a policy has matched are lost, so
                    # the first observation is re-sent every 0.5 s until it is answered (at most
                    # wait_for_policy seconds); the policy resets on every t = 0 observation.
                    deadline = time.monotonic() + float(self.cfg["wait_for_policy"])
                    want0 = (0, self.obs_stamp)
                    while self._answer != want0 and time.monotonic() < deadline and not self._stop:
                        if self._cond.wait_for(lambda w=want0: self._answer == w or self._stop, timeout=0.5):
                            break
                        if self.step != 0:
                            return  # a reset or step happened meanwhile
                        self._publish_observation()
                        want0 = (0, self.obs_stamp)
                    if self._stop:
                        return
                want = (self.step, self.obs_stamp)
                ok = self._cond.wait_for(
                    lambda: self._answer == want or self._stop, timeout=float(self.cfg["lockstep_timeout"])
                )
                if self._stop:
                    return
                if not ok:
                    self.stats.miss()
                self.stats.tick(time.perf_counter())
                self._advance_locked()

        def _advance_locked(self) -> None:
            """One policy period under the lock: step physics, publish, apply the episode rules."""
            if self.done:
                self._publish_observation()  # hold the final state, keep the topics alive
                return
            self.sim.step(self.targets)
            self.step += 1
            self._periods += 1
            if self._pending_steps > 0:
                self._pending_steps -= 1
            self._cond.notify_all()  # ~/step_simulation waits on the step count
            self._publish_observation()
            term = None if self.terminated else self.sim.termination(self.protocol)
            max_steps = int(self.cfg["max_steps"])
            if term is not None:
                self.terminated = True  # announced once; with end_on_termination false the sim runs on
                self._event(1, term)
                self.done = bool(self.cfg["end_on_termination"])
            if not self.done and max_steps and self.step >= max_steps:
                dx = float(self.sim.base_pos()[0]) - self.start_x
                need = self.protocol.required_displacement(self.speed)
                full = self.step >= self.protocol.policy_calls
                success = full and dx >= need and not self.terminated
                self._event(2 if success else 3, f"dx={dx:.3f} m required={need:.3f} m steps={self.step}")
                self.done = True
            if self.done:
                self._end_text = f"ended at step {self.step}: {term or 'completed'}"
                self.get_logger().info(
                    f"episode over at step {self.step} (t={self.sim.time:.2f} s): "
                    f"{term or 'completed'}; {self.stats.line()}; call ~/reset for a new one"
                )
                self._cond.notify_all()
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
            self._close_scene()
            super().destroy_node()

    return SimNode()


def _rotate_inverse(quat_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate world vector ``v`` into the body frame of ``quat_wxyz`` (body -> world)."""
    import mujoco

    out = np.empty(3)
    inv = np.array([quat_wxyz[0], -quat_wxyz[1], -quat_wxyz[2], -quat_wxyz[3]])
    mujoco.mju_rotVecQuat(out, v, inv)
    return out


def spin(node) -> None:
    """Spin ``node`` here and its helper node ``step_node`` in a second thread."""
    spin_with_helper(node, node.step_node, "step_service")


def main(argv: list[str] | None = None) -> int:
    return run_node(
        NAME,
        make_node,
        lambda: usage(NAME, __doc__.split("\n\n")[0], "sim", NAME, PARAM_HELP),
        argv,
        spin=spin,
    )
