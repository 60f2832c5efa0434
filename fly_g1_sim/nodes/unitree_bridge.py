"""unitree_bridge: the project's policy topics on Unitree's low-level G1 interface (unitree_hg).

LowState (lowstate_topic, default /lowstate = DDS rt/lowstate) -> /joint_states (sensor_msgs/JointState, 29
joints, SDK order) + /imu (sensor_msgs/Imu), as sim_node publishes them, stamped tick x tick_period, one
pair per policy period (the LowState whose tick enters a new 1/50 s period). Every LowState value is checked
against config/robot.yaml input_ranges; a bad one is rejected and counted.
/fly_g1/joint_targets (fly_g1_msgs/JointTargets) -> LowCmd (lowcmd_topic, default /lowcmd): slots 0-28 the
body in SDK order, enabled; 29-34 disabled; mode_pr 0; mode_machine copied from LowState; Unitree's CRC;
re-sent at ``rate`` Hz (default 500).
A safety state machine (fly_g1_sim.unitree.safety) decides what is sent: nothing until LowState ticks
advance, then damping (kp 0); ``~/start`` (std_srvs/srv/Trigger) ramps to the spawn pose over ramp_time,
then the policy's targets (clamped to the joint limits, gains capped); damping again on stale targets
(stale_periods), tilt beyond tilt_limit, targets beyond the limits by target_fault_margin or unreadable,
LowState lost, ``~/stop`` (Trigger), Ctrl-C (damping for shutdown_damping s, then exit) or another LowCmd
publisher on the topic (checked every peer_check_period s; one there at start: the node refuses to start).
Every transition is logged and published, latched, on /fly_g1/bridge/events (std_msgs/String, JSON:
time, from, to, reason), which a bag records like every topic. ~/input_stats answers the input counts.
lockstep (SIMULATION ONLY, with unitree_sim_node mode lockstep): policy from the first LowState without a
ramp, one LowCmd per accepted targets (and per LowState while damping), tagged with the answered tick in
reserve[0]; no timed re-send; with wait_for_subscriber (a node name, e.g. the recorder's) LowStates are
forwarded only subscriber_settle s after that node subscribes /joint_states, /imu, the LowState topic and
/fly_g1/odom (so a
recording started first holds the episode from step 0; the strict sim re-sends LowState 0 until answered).
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time

import numpy as np
import rclpy
from fly_g1_msgs.msg import JointTargets
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from unitree_hg.msg import LowCmd, LowState

from fly_g1_sim.bridge import (
    TOPIC_IMU,
    TOPIC_JOINT_STATES,
    TOPIC_ODOM,
    TOPIC_TARGETS,
    MessageError,
    TargetLimits,
    fill_imu,
    fill_joint_state,
    reading_from_msgs,
    sec_to_stamp,
    stamp_to_sec,
    targets_from_msg,
)
from fly_g1_sim.input_ranges import InputCounters, input_ranges
from fly_g1_sim.nodes.base import (
    create_counted_subscription,
    create_input_stats_service,
    declare_parameters,
    matched_by,
    usage,
)
from fly_g1_sim.nodes.qos import LATCHED
from fly_g1_sim.robot import robot_params
from fly_g1_sim.signals import restore_sigint
from fly_g1_sim.unitree.layout import to_cdr
from fly_g1_sim.unitree.limits import bridge_settings
from fly_g1_sim.unitree.messages import build_lowcmd, read_lowstate
from fly_g1_sim.unitree.safety import Mode, SafetyCore

NAME = "unitree_bridge"
TOPIC_BRIDGE_EVENTS = "/fly_g1/bridge/events"
PARAM_HELP = {
    "lowstate_topic": "unitree_hg/LowState input (DDS rt/lowstate)",
    "lowcmd_topic": "unitree_hg/LowCmd output (DDS rt/lowcmd)",
    "tick_period": "[s] LowState tick unit (stamp of /joint_states and /imu = tick x this)",
    "rate": "[Hz] LowCmd re-send rate",
    "stale_periods": "policy periods without targets in mode policy before damping",
    "state_timeout": "[s] LowState tick not advancing this long: lost, damping",
    "ramp_time": "[s] ramp to the spawn pose after ~/start",
    "tilt_limit": "[rad] |roll| or |pitch| beyond this in ramp or policy: damping",
    "target_fault_margin": "[rad] targets beyond the joint limits by more: damping (else clamped)",
    "damping_kd_scale": "damping kd = this x the contract kd (kp = 0)",
    "kp_cap_scale": "policy kp capped at this x the contract kp",
    "kd_cap_scale": "policy kd capped at this x the contract kd",
    "peer_wait": "[s] discovery wait before checking for another LowCmd publisher",
    "peer_check_period": "[s] period of the check for another LowCmd publisher",
    "shutdown_damping": "[s] damping sent after Ctrl-C before exiting",
    "wait_for_subscriber": "lockstep: node whose subscriptions the first forwarded LowState awaits",
    "subscriber_settle": "[s] and this long after it first does",
    "lockstep": "SIMULATION ONLY: with unitree_sim_node mode lockstep (no ramp, tagged commands)",
    "frame_id": "frame_id of /imu",
    "error_throttle": "[s] throttle of bad-input error logs",
}


class AnotherPublisherError(RuntimeError):
    """Another node already publishes LowCmd on the topic: two commanders must never drive one robot."""


class UnitreeBridge(Node):
    """LowState <-> the policy's topics through a :class:`~fly_g1_sim.unitree.safety.SafetyCore`."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.cfg = declare_parameters(self, "unitree", NAME)
        self.settings = bridge_settings(self.cfg)  # ValueError naming the parameter
        self.core = SafetyCore(self.settings)
        self.lockstep = bool(self.cfg["lockstep"])
        self.tick_period = float(self.cfg["tick_period"])
        if not self.tick_period > 0:
            raise ValueError(f"parameter tick_period must be > 0, got {self.tick_period}")
        self.ticks_per_call = max(1, round(1.0 / (robot_params().policy_hz * self.tick_period)))
        self.ranges = input_ranges()
        self.parse_limits = TargetLimits(
            low=np.full(29, -np.inf), high=np.full(29, np.inf), ranges=self.ranges
        )  # the limits are the core's; this only reads names, NaN and gain ranges
        self.counters = InputCounters()
        self.topic_state, self.topic_cmd = str(self.cfg["lowstate_topic"]), str(self.cfg["lowcmd_topic"])
        self.counters.declare(self.topic_state, TOPIC_TARGETS, "~/start", "~/stop")
        self._lock = threading.Lock()
        self._last_call: int | None = None
        self._subscriber_ready = not (self.lockstep and self.cfg["wait_for_subscriber"])
        self._subscriber_seen: float | None = None

        self._refuse_if_commanded()
        self.pub_cmd = self.create_publisher(LowCmd, self.topic_cmd, 10)
        self.pub_js = self.create_publisher(JointState, TOPIC_JOINT_STATES, 10)
        self.pub_imu = self.create_publisher(Imu, TOPIC_IMU, 10)
        self.pub_events = self.create_publisher(String, TOPIC_BRIDGE_EVENTS, LATCHED)
        create_counted_subscription(self, LowState, self.topic_state, self._on_state, 10, self.counters)
        create_counted_subscription(self, JointTargets, TOPIC_TARGETS, self._on_targets, 10, self.counters)
        self.create_service(Trigger, "~/start", self._srv_start)
        self.create_service(Trigger, "~/stop", self._srv_stop)
        create_input_stats_service(self, self.counters)
        if not self.lockstep:
            self.create_timer(1.0 / float(self.cfg["rate"]), self._send_periodic)
        self.create_timer(float(self.cfg["peer_check_period"]), self._check_peers)
        self.get_logger().info(
            f"unitree_bridge ready: {self.topic_state} -> {TOPIC_JOINT_STATES} + {TOPIC_IMU}; "
            f"{TOPIC_TARGETS} -> {self.topic_cmd} at {self.cfg['rate']} Hz; lockstep={self.lockstep}; "
            "waiting for a live LowState (then damping; call ~/start to ramp to the spawn pose)"
        )

    # ------------------------------------------------------------------ start-up check
    def _refuse_if_commanded(self) -> None:
        """Wait peer_wait s for discovery; AnotherPublisherError if some node publishes LowCmd already."""
        time.sleep(float(self.cfg["peer_wait"]))
        others = self.get_publishers_info_by_topic(self.topic_cmd)
        if others:
            names = ", ".join(sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in others}))
            raise AnotherPublisherError(
                f"refusing to start: {len(others)} other publisher(s) of {self.topic_cmd} ({names}); "
                "stop them first (one commander per robot)"
            )

    def _check_peers(self) -> None:
        n = self.count_publishers(self.topic_cmd)  # ours included
        if n > 1:
            with self._lock:
                self.core.stop(time.monotonic(), f"another LowCmd publisher on {self.topic_cmd} ({n - 1})")
            self.get_logger().error(
                f"{n - 1} other publisher(s) of {self.topic_cmd}: damping",
                throttle_duration_sec=float(self.cfg["error_throttle"]),
            )
            self._flush_transitions()

    # ------------------------------------------------------------------ inputs
    def _on_state(self, msg: LowState) -> None:
        self.counters.received(self.topic_state)
        try:
            state = read_lowstate(msg)
            js, imu = JointState(), Imu()
            fill_joint_state(js, state.reading, state.tau_est)
            fill_imu(imu, state.reading, state.accel, str(self.cfg["frame_id"]))
            reading_from_msgs(js, imu, self.ranges)  # every value in config/robot.yaml input_ranges
        except (MessageError, ValueError, TypeError, IndexError) as exc:
            count = self.counters.rejected(self.topic_state)
            self.get_logger().error(
                f"rejected LowState ({count} so far): {exc}",
                throttle_duration_sec=float(self.cfg["error_throttle"]),
            )
            return
        if not self._subscriber_ready and not self._check_subscriber():
            return  # the strict sim re-sends LowState 0 until it is answered
        now = time.monotonic()
        with self._lock:
            self.core.on_state(
                now, state.tick, state.reading.q_sdk, state.reading.quat_wxyz, state.mode_machine
            )
            damping_reply = self.lockstep and self.core.mode is Mode.DAMPING
        if self._observation_due(state.tick):
            stamp = js.header.stamp
            sec_to_stamp(state.tick * self.tick_period, stamp)
            imu.header.stamp = stamp
            self.pub_imu.publish(imu)
            self.pub_js.publish(js)
        if damping_reply:
            self._send(tag=state.tick)
        self._flush_transitions()

    def _check_subscriber(self) -> bool:
        """Whether subscriber_settle s have passed since node wait_for_subscriber was first seen to have
        matched /joint_states and /imu and to subscribe the LowState topic and /fly_g1/odom (remembered)."""
        name = str(self.cfg["wait_for_subscriber"])
        listed = all(
            any(i.node_name == name for i in self.get_subscriptions_info_by_topic(t))
            for t in (self.topic_state, TOPIC_ODOM)
        )
        if self._subscriber_seen is None:
            if listed and all(matched_by(self, p, name) for p in (self.pub_js, self.pub_imu)):
                self._subscriber_seen = time.monotonic()
                self.get_logger().info(f"{name} subscribes; forwarding in {self.cfg['subscriber_settle']} s")
            return False
        settle = float(self.cfg["subscriber_settle"])
        self._subscriber_ready = time.monotonic() - self._subscriber_seen >= settle
        return self._subscriber_ready

    def _observation_due(self, tick: int) -> bool:
        """One observation per policy period: the first LowState in a new period (every one in lockstep)."""
        if self.lockstep:
            return True
        call = tick // self.ticks_per_call
        due = self._last_call is None or call != self._last_call
        self._last_call = call
        return due

    def _on_targets(self, msg: JointTargets) -> None:
        self.counters.received(TOPIC_TARGETS)
        now = time.monotonic()
        try:
            q, kp, kd = targets_from_msg(msg, self.parse_limits)
            with self._lock:
                problem = self.core.on_targets(now, q, kp, kd)
        except (MessageError, ValueError, TypeError) as exc:
            with self._lock:
                self.core.reject(now, str(exc))
            problem = str(exc)
        if problem is not None:
            count = self.counters.rejected(TOPIC_TARGETS)
            self.get_logger().error(
                f"rejected joint targets ({count} so far): {problem}",
                throttle_duration_sec=float(self.cfg["error_throttle"]),
            )
        elif self.lockstep:
            self._send(tag=round(stamp_to_sec(msg.header.stamp) / self.tick_period))
        self._flush_transitions()

    def _srv_start(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.counters.received("~/start")
        with self._lock:
            res.success, res.message = self.core.start(time.monotonic())
        if not res.success:
            self.counters.rejected("~/start")
            self.get_logger().warning(f"start refused: {res.message}")
        self._flush_transitions()
        return res

    def _srv_stop(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.counters.received("~/stop")
        with self._lock:
            res.success, res.message = self.core.stop(time.monotonic(), "operator stop (~/stop)")
        self._flush_transitions()
        return res

    # ------------------------------------------------------------------ output
    def _send_periodic(self) -> None:
        now = time.monotonic()
        with self._lock:
            self.core.update(now)
        self._send(now=now)
        self._flush_transitions()

    def _send(self, now: float | None = None, tag: int = 0) -> bool:
        """Publish the current command (nothing in WAIT); whether one was sent."""
        now = time.monotonic() if now is None else now
        with self._lock:
            targets = self.core.command(now)
            mode_machine = self.core.mode_machine
        if targets is None:
            return False
        cmd = build_lowcmd(targets, mode_machine, tag=tag if self.lockstep else 0)
        self.pub_cmd.publish(to_cdr(cmd))  # serialized here: a message object costs ~0.2 ms more per send
        return True

    def _flush_transitions(self) -> None:
        with self._lock:
            transitions = self.core.drain()
        for tr in transitions:
            text = tr.text()
            if tr.target is Mode.DAMPING and tr.source is not Mode.WAIT:
                self.get_logger().warning(f"safety: {text}")
            else:
                self.get_logger().info(f"safety: {text}")
            payload = {"time": tr.time, "from": tr.source.value, "to": tr.target.value, "reason": tr.reason}
            self.pub_events.publish(String(data=json.dumps(payload)))

    def damp_and_stop(self, reason: str) -> None:
        """Ctrl-C: damping for shutdown_damping s (at ``rate``), then return."""
        with self._lock:
            self.core.stop(time.monotonic(), reason)
        self._flush_transitions()
        end = time.monotonic() + float(self.cfg["shutdown_damping"])
        while time.monotonic() < end:
            self._send()
            time.sleep(1.0 / float(self.cfg["rate"]))


def main(args: list[str] | None = None) -> int:
    """``ros2 run fly_g1_sim unitree_bridge``: Ctrl-C (or SIGTERM) sends damping before the node exits."""
    restore_sigint()
    argv = list(sys.argv if args is None else args)
    user_args = rclpy.utilities.remove_ros_args(argv)[1:]
    if any(a in ("-h", "--help") for a in user_args):
        print(usage(NAME, __doc__.split("\n\n")[0], "unitree", NAME, PARAM_HELP))
        return 0
    if user_args:
        sys.stderr.write(
            f"{NAME}: error: unexpected arguments {user_args} (parameters go after --ros-args -p)\n"
        )
        return 2
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    reason = ["Ctrl-C"]

    def on_signal(signum, _frame) -> None:
        reason[0] = "Ctrl-C" if signum == signal.SIGINT else f"signal {signum}"
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    try:
        node = UnitreeBridge()
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok(context=node.context):
            executor.spin_once(timeout_sec=0.05)
        if rclpy.ok(context=node.context):
            node.damp_and_stop(reason[0])
    except ExternalShutdownException:
        pass
    except (AnotherPublisherError, ValueError) as exc:
        sys.stderr.write(f"{NAME}: error: {exc}\n")
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
