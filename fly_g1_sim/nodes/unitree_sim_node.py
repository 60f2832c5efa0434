"""unitree_sim_node: a strict simulated G1 on Unitree's low-level interface (unitree_hg LowState / LowCmd).

The simulator and episode of sim_node (fly_g1_sim.runner.Simulator, fly_g1_sim.lockstep.LockstepCore:
terrain, spawn, termination, success, events), spoken over Unitree's topics: once per 50 Hz policy period it
publishes lowstate_topic (unitree_hg/LowState: tick = sim time in ms, mode_machine, IMU, slots 0-28 the body
in SDK order; float32 as on the robot), /clock, /fly_g1/odom (ground truth), /fly_g1/events and, latched at
reset, /cmd_vel. From lowcmd_topic (unitree_hg/LowCmd) it takes the latest accepted command and applies tau
+ kp (q* - q) + kd (dq* - dq) at every physics substep (fly_g1_sim.unitree.strict; the command is latched at
the 20 ms period boundaries). It REJECTS, counts and logs (throttled) what the real robot would: bytes that
are no LowCmd, a wrong CRC, a wrong mode_machine, an unknown motor mode, NaN/inf, a driven disabled motor;
the previous command is held. ~/input_stats (std_srvs/srv/Trigger) answers the counts as JSON (lowcmd_topic
and one entry per reason, "<topic>:<reason>"). ~/reset (fly_g1_msgs/srv/Reset) starts a new episode. hoist:
an elastic band holds hoist_body (the torso) where it spawned (as unitree_mujoco's), so damping hangs the
robot instead of dropping it; ~/set_hoist (std_srvs/srv/SetBool) engages or releases it.
Modes: lockstep (wait for the LowCmd answering each LowState: its reserve[0] carries the LowState's tick, as
unitree_bridge lockstep:=true sends; LowState 0 is re-sent every 0.5 s until answered) and realtime (50 Hz
against the wall clock, the latest command whatever it answers).
"""

from __future__ import annotations

import threading
import time

import numpy as np
import rclpy
from fly_g1_msgs.msg import EpisodeEvent as EpisodeEventMsg
from fly_g1_msgs.srv import Reset
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool
from unitree_hg.msg import LowCmd, LowState

from fly_g1_sim.bridge import TOPIC_CMD_VEL, TOPIC_EVENTS, TOPIC_ODOM, episode_event, sec_to_stamp
from fly_g1_sim.episode import load_protocol, roll_pitch_yaw
from fly_g1_sim.events import EpisodeEvent
from fly_g1_sim.input_ranges import InputCounters, input_ranges
from fly_g1_sim.lockstep import LockstepCore, TargetsVerdict, episode_terrain, reset_problems
from fly_g1_sim.nodes.base import (
    create_input_stats_service,
    declare_parameters,
    run_node,
    usage,
)
from fly_g1_sim.nodes.qos import LATCHED, LATCHED_LAST
from fly_g1_sim.runner import Simulator
from fly_g1_sim.terrain import terrain_names
from fly_g1_sim.unitree import strict
from fly_g1_sim.unitree.layout import from_cdr
from fly_g1_sim.unitree.messages import LOCKSTEP_TAG, fill_lowstate

NAME = "unitree_sim_node"
TICK = 0.001
"""[s] LowState tick unit (the robot's 1 ms)."""
PARAM_HELP = {
    "mode": "realtime | lockstep",
    "lowstate_topic": "unitree_hg/LowState output (DDS rt/lowstate)",
    "lowcmd_topic": "unitree_hg/LowCmd input (DDS rt/lowcmd)",
    "terrain": "terrain instance (" + ", ".join(terrain_names()) + ")",
    "speed": "forward command [m/s] published on /cmd_vel at reset",
    "yaw_offset": "initial yaw offset [rad]",
    "seed": "terrain seed (0 = evaluation instance)",
    "hoist": "elastic band on hoist_body at its spawn position (~/set_hoist)",
    "hoist_body": "the body the hoist holds (at its centre of mass)",
    "hoist_stiffness": "[N/m] of the hoist",
    "hoist_damping": "[N s/m] of the hoist",
    "mode_machine": "the robot type announced in LowState; LowCmds must copy it",
    "wait_for_bridge": "[s] lockstep: re-send LowState 0 until a LowCmd answers, at most this long",
    "lockstep_timeout": "[s] wait for the answering LowCmd before holding the previous command",
    "max_steps": "policy periods per episode (0 = unlimited)",
    "end_on_termination": "stop advancing when a termination rule fires",
    "exit_when_done": "shut down when the episode ends",
    "publish_odometry": "publish base ground truth on /fly_g1/odom",
    "lowcmd_depth": "queue depth (KEEP_LAST) of the LowCmd subscription",
    "stats_period": "[s] log period of step and input counts",
    "error_throttle": "[s] throttle of rejection logs",
}


class UnitreeSimNode(Node):
    """The strict simulated G1: a LockstepCore behind LowState / LowCmd."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.cfg = declare_parameters(self, "unitree", NAME)
        if self.cfg["mode"] not in ("realtime", "lockstep"):
            raise ValueError(f"parameter mode must be 'realtime' or 'lockstep', got '{self.cfg['mode']}'")
        self.lockstep = self.cfg["mode"] == "lockstep"
        self.mode_machine = int(self.cfg["mode_machine"])
        if not 0 <= self.mode_machine <= 255:
            raise ValueError(f"parameter mode_machine must be in [0, 255], got {self.mode_machine}")
        self.sim = Simulator(episode_terrain(self.cfg["terrain"], int(self.cfg["seed"])))
        self.period = 1.0 / self.sim.params.policy_hz
        self.ranges = input_ranges()
        self.topic_cmd = str(self.cfg["lowcmd_topic"])
        self.counters = InputCounters()
        self.counters.declare(
            self.topic_cmd, "~/reset", *(f"{self.topic_cmd}:{r}" for r in strict.REJECTIONS)
        )
        self._accel_adr = int(self.sim.model.sensor("base_accel").adr[0])
        self.pub_state = self.create_publisher(LowState, str(self.cfg["lowstate_topic"]), 10)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_odom = self.create_publisher(Odometry, TOPIC_ODOM, 10)
        self.pub_events = self.create_publisher(EpisodeEventMsg, TOPIC_EVENTS, LATCHED)
        self.pub_cmd_vel = self.create_publisher(Twist, TOPIC_CMD_VEL, LATCHED_LAST)
        # raw bytes, read by fly_g1_sim.unitree.layout.from_cdr: ~0.2 ms less per command than a message
        self.create_subscription(
            LowCmd, self.topic_cmd, self._on_lowcmd, int(self.cfg["lowcmd_depth"]), raw=True
        )
        self.create_service(Reset, "~/reset", self._srv_reset)
        self.create_service(SetBool, "~/set_hoist", self._srv_hoist)
        self.hoist = strict.Hoist(float(self.cfg["hoist_stiffness"]), float(self.cfg["hoist_damping"]))
        self.hoisted = bool(self.cfg["hoist"])
        self.anchor = np.zeros(3)
        self.hoist_body = int(self.sim.model.body(str(self.cfg["hoist_body"])).id)  # KeyError: no such body
        create_input_stats_service(self, self.counters)
        self._cond = threading.Condition(threading.Lock())
        self._stop = False
        self.misses = 0
        self.core = LockstepCore(
            self.sim, load_protocol(), self, lockstep=self.lockstep, max_steps=int(self.cfg["max_steps"]),
            end_on_termination=bool(self.cfg["end_on_termination"]), paused=False,
        )  # fmt: skip
        with self._cond:
            self._reset_locked(self.cfg["terrain"], float(self.cfg["speed"]), float(self.cfg["yaw_offset"]),
                               int(self.cfg["seed"]))  # fmt: skip
        self.get_logger().info(
            f"unitree_sim_node ready: mode={self.cfg['mode']} terrain={self.sim.terrain.name} "
            f"speed={self.core.speed} mode_machine={self.mode_machine}; strict: wrong CRC, mode_machine, "
            "NaN and driven disabled motors are rejected"
        )
        self._thread = threading.Thread(target=self._loop, name="unitree_sim_loop", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ outputs of the core
    def observation(self) -> None:
        reading = self.sim.sensed().reading
        t = self.sim.time
        msg = LowState()
        accel = self.sim.data.sensordata[self._accel_adr : self._accel_adr + 3]
        rpy = roll_pitch_yaw(reading.quat_wxyz)
        fill_lowstate(msg, self.tick(), self.mode_machine, reading, accel, self.sim.data.actuator_force, rpy)
        clock = Clock()
        sec_to_stamp(t, clock.clock)
        self.pub_clock.publish(clock)
        if self.cfg["publish_odometry"]:
            self.pub_odom.publish(self._odometry(clock.clock))
        self.pub_state.publish(msg)

    def tick(self) -> int:
        """The LowState tick of the current state: sim time in ms."""
        return round(self.sim.time / TICK)

    def event(self, kind: EpisodeEvent, reason: str) -> None:
        c = self.core
        self.pub_events.publish(
            episode_event(
                EpisodeEventMsg,
                kind,
                reason,
                self.sim.terrain.name,
                c.speed,
                c.yaw_offset,
                c.seed,
                c.step,
                self.sim.time,
            )
        )

    def command(self, speed: float) -> None:
        cmd = Twist()
        cmd.linear.x = float(speed)
        self.pub_cmd_vel.publish(cmd)

    def terrain(self) -> None:
        """No markers here (sim_node's scene publisher draws them)."""

    def _odometry(self, stamp) -> Odometry:
        """Base ground truth: pose in the world, twist in the body frame (as sim_node's)."""
        import mujoco

        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id, odom.child_frame_id = "world", "pelvis"
        p, q = self.sim.base_pos(), self.sim.base_quat()
        pose = odom.pose.pose
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
        pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = (float(v) for v in q)
        v_body = np.empty(3)
        mujoco.mju_rotVecQuat(v_body, self.sim.base_lin_vel(), np.array([q[0], -q[1], -q[2], -q[3]]))
        w = self.sim.base_ang_vel()
        tw = odom.twist.twist
        tw.linear.x, tw.linear.y, tw.linear.z = (float(v) for v in v_body)
        tw.angular.x, tw.angular.y, tw.angular.z = (float(v) for v in w)
        return odom

    # ------------------------------------------------------------------ inputs
    def _on_lowcmd(self, data: bytes) -> None:
        self.counters.received(self.topic_cmd)
        try:
            cmd = from_cdr(data)
            verdict = strict.check_lowcmd(cmd, self.mode_machine)
        except (ValueError, TypeError, IndexError) as exc:
            verdict = ("malformed", str(exc))
        if verdict is not None:
            reason, detail = verdict
            count = self.counters.rejected(self.topic_cmd)
            self.counters.received(f"{self.topic_cmd}:{reason}")
            self.counters.rejected(f"{self.topic_cmd}:{reason}")
            self.get_logger().error(
                f"rejected LowCmd ({count} so far; {reason}): {detail}; holding the previous command",
                throttle_duration_sec=float(self.cfg["error_throttle"]),
            )
            return
        terms = strict.pd_terms(cmd)
        with self._cond:
            core = self.core
            tag = int(cmd.reserve[LOCKSTEP_TAG])
            answer = (
                (core.step, core.obs_stamp) if (not self.lockstep or tag == self.tick()) else (-1, (0, 0))
            )
            verdict = core.on_targets(answer[0], answer[1], terms.ctrl, terms.gain, terms.kd)
            if verdict in (TargetsVerdict.ACCEPTED, TargetsVerdict.RESUMED):
                strict.set_feedforward(self.sim, terms.bias0)
                self._cond.notify_all()

    def _srv_reset(self, req: Reset.Request, res: Reset.Response) -> Reset.Response:
        self.counters.received("~/reset")
        terrain = req.terrain or self.sim.terrain.name
        problems = reset_problems(terrain, req.speed, req.yaw_offset, self.ranges)
        if problems:
            self.counters.rejected("~/reset")
            res.success, res.message = False, "; ".join(problems) + "; nothing changed"
            return res
        with self._cond:
            self._reset_locked(terrain, float(req.speed), float(req.yaw_offset), int(req.seed))
            self._cond.notify_all()
        res.success, res.message = (
            True,
            f"reset: terrain={terrain} speed={req.speed} yaw_offset={req.yaw_offset}",
        )
        return res

    def _srv_hoist(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.counters.received("~/set_hoist")
        with self._cond:
            self.hoisted = bool(req.data)
            if not self.hoisted:
                self.sim.data.xfrc_applied[self.hoist_body, :3] = 0.0
        res.success, res.message = True, "hoist engaged" if req.data else "hoist released"
        self.get_logger().info(res.message)
        return res

    def _reset_locked(self, terrain: str, speed: float, yaw: float, seed: int) -> None:
        strict.clear_feedforward(self.sim)
        self.core.reset(episode_terrain(terrain, seed), speed, yaw, seed)
        self.anchor = self.sim.data.xipos[self.hoist_body].copy()

    def _apply_hoist_locked(self) -> None:
        """The hoist's force for the coming period, from the current pelvis state (held 20 ms)."""
        if self.hoisted:
            import mujoco

            m, d, b = self.sim.model, self.sim.data, self.hoist_body
            vel = np.zeros(6)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)  # world frame: (ang, lin)
            d.xfrc_applied[b, :3] = self.hoist.force(self.anchor, d.xipos[b], vel[3:])

    # ------------------------------------------------------------------ loop
    def _loop(self) -> None:
        next_tick = time.perf_counter()
        last_stats = time.monotonic()
        while not self._stop and rclpy.ok(context=self.context):
            try:
                if self.lockstep:
                    self._advance_lockstep()
                else:
                    next_tick += self.period
                    delay = next_tick - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                    elif delay < -self.period:
                        next_tick = time.perf_counter()
                    with self._cond:
                        self._advance_locked()
            except Exception:  # Ctrl-C shuts the context down under the loop
                if self._stop or not rclpy.ok(context=self.context):
                    return
                raise
            if time.monotonic() - last_stats >= float(self.cfg["stats_period"]):
                last_stats = time.monotonic()
                self.get_logger().info(
                    f"{self.cfg['mode']}: step {self.core.step}, missed {self.misses}; "
                    f"inputs: {self.counters.line()}"
                )

    def _advance_lockstep(self) -> None:
        core = self.core
        with self._cond:
            if core.done:
                self._cond.wait(0.05)
                return
            if core.step == 0:  # discovery: re-send LowState 0 until a LowCmd answers it
                deadline = time.monotonic() + float(self.cfg["wait_for_bridge"])
                while not core.answered() and time.monotonic() < deadline and not self._stop:
                    if self._cond.wait_for(lambda: core.answered() or self._stop, timeout=0.5):
                        break
                    if core.step != 0:
                        return
                    core.publish_observation()
                if self._stop:
                    return
            ok = self._cond.wait_for(
                lambda: core.answered() or self._stop, timeout=float(self.cfg["lockstep_timeout"])
            )
            if self._stop:
                return
            if not ok:
                self.misses += 1
            self._advance_locked()

    def _advance_locked(self) -> None:
        self._apply_hoist_locked()
        ending = self.core.advance()
        if ending is None:
            return
        self.get_logger().info(f"episode over at step {self.core.step} (t={self.sim.time:.2f} s): {ending}")
        if self.cfg["exit_when_done"]:
            threading.Thread(target=self._exit_soon, daemon=True).start()

    def _exit_soon(self) -> None:
        time.sleep(1.0)  # let subscribers receive the final messages
        self._stop = True
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout=5.0)
        self.context.try_shutdown()

    def destroy_node(self) -> None:
        self._stop = True
        with self._cond:
            self._cond.notify_all()
        if getattr(self, "_thread", None) is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run fly_g1_sim unitree_sim_node``: ``args`` is the command line (default ``sys.argv``)."""
    return run_node(
        NAME, UnitreeSimNode, lambda: usage(NAME, __doc__.split("\n\n")[0], "unitree", NAME, PARAM_HELP), args
    )
