"""sim_node over ROS: topics and rate, bad targets, pause/step, reset, lockstep, episode rules, shutdown.

Each test starts its own sim_node (``ros2 run fly_g1_sim sim_node``) on a random ROS_DOMAIN_ID with the
loopback-only profile and talks to it through an in-test rclpy client (test_support.rosclient).
"""

from __future__ import annotations

import math
import re
import signal
import threading

import numpy as np
import pytest

from test_support.rosclient import wait_quiet

pytestmark = pytest.mark.ros

PERIOD = 0.02  # s, one policy period (50 Hz)
NODE = "/sim_node"


def start_sim(procs, env, **params):
    """sim_node with ``params``; without the hold for a policy (hold_for_policy) unless a test names it, so
    that tests without a policy see the episode run."""
    params.setdefault("hold_for_policy", False)
    return procs.start_node("sim_node", env, "sim_node ready", timeout=30, **params)


def t_of(msg) -> float:
    from test_support.rosclient import stamp_sec

    return stamp_sec(msg.header.stamp)


def connect(ros, sim, *topics) -> None:
    for topic in topics:
        assert ros.wait_for_publishers(topic, timeout=15), f"no publisher on {topic}\n{sim.output()}"


def reset_request(terrain="", speed=0.5, yaw=0.0, seed=0):
    from fly_g1_msgs.srv import Reset

    return Reset.Request(terrain=terrain, speed=speed, yaw_offset=yaw, seed=seed)


def start_episode_watched(procs, env, ros, **params):
    """A realtime sim_node started paused, un-paused once the test's latched /fly_g1/events subscription
    is matched: a short episode with exit_when_done can otherwise end, and the node exit, before a slow
    discovery (cold start, loaded CI machine) lets the events through. Returns (sim, events)."""
    from fly_g1_msgs.msg import EpisodeEvent
    from std_srvs.srv import SetBool

    from test_support.rosclient import latched_qos

    events = ros.collect("/fly_g1/events", EpisodeEvent, latched_qos())
    sim = start_sim(procs, env, mode="realtime", start_paused=True, **params)
    connect(ros, sim, "/fly_g1/events")
    assert ros.wait_until(lambda: len(events) >= 1, timeout=15), f"no latched RESET event\n{sim.output()}"
    res = ros.call(SetBool, f"{NODE}/set_pause", SetBool.Request(data=False), timeout=10)
    assert res.success, res
    return sim, events


def lockstep_start(ros, sim, responder) -> None:
    """Connect ``responder`` to a lockstep sim: the sim waits for a policy (wait_for_policy) before step 0
    and re-sends observation 0 once one has connected (the first one went out before discovery)."""
    connect(ros, sim, "/joint_states")
    assert ros.wait_for_subscribers(responder.topic, timeout=15), sim.output()
    assert ros.wait_until(lambda: responder.answered > 0, timeout=20), sim.output()


# ---------------------------------------------------------------------------------------------- realtime
def test_realtime_publishes_all_topics_at_50hz(ros_env, procs, ros):
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    from fly_g1_sim.joints import SDK_JOINT_NAMES

    # the episode does not end at the fall (~1.4 s): sim time keeps advancing, one state per period
    sim = start_sim(procs, ros_env, mode="realtime", end_on_termination=False)
    states = ros.collect("/joint_states", JointState)
    others = {t: ros.collect(t, m) for t, m in (("/imu", Imu), ("/clock", Clock), ("/fly_g1/odom", Odometry))}
    connect(ros, sim, "/joint_states", *others)
    assert ros.wait_until(lambda: len(states) >= 126, timeout=60), f"{len(states)} states\n{sim.output()}"
    items = states.items
    stamps = np.array([t_of(m) for _, m in items])
    steps = np.round(np.diff(stamps) / PERIOD)
    assert np.all(steps >= 1) and np.mean(steps == 1) >= 0.95, steps  # one state per period, in order
    sim_rate = (len(items) - 1) / (stamps[-1] - stamps[0])  # states per second of sim time
    realtime = (stamps[-1] - stamps[0]) / (items[-1][0] - items[0][0])  # sim seconds per wall second
    assert 45.0 <= sim_rate <= 55.0 and 0.9 <= realtime <= 1.1, f"{sim_rate:.1f} Hz, x{realtime:.3f}"
    msg = items[-1][1]
    assert tuple(msg.name) == SDK_JOINT_NAMES
    assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 29
    for topic, box in others.items():
        assert len(box) > 0.5 * len(items), f"{topic}: {len(box)} messages vs {len(items)} joint_states"
    assert sim.proc.poll() is None


# -------------------------------------------------------------------------------------------- hold for policy
def test_sim_holds_the_robot_at_step_0_until_a_policy_answers(ros_env, procs, ros):
    """The README's first two commands (sim_node, a policy seconds later): the realtime sim holds step 0
    (observation 0 re-sent, no sim time), warns that no policy has come, and starts the episode, saying
    so, once the policy answers observation 0."""
    from rosgraph_msgs.msg import Clock

    from test_support.rosclient import Responder

    sim = start_sim(
        procs, ros_env, mode="realtime", hold_for_policy=True, policy_wait_warn=1.0, resend_period=0.2,
        end_on_termination=False,
    )  # fmt: skip
    clock = ros.collect("/clock", Clock)
    connect(ros, sim, "/clock")
    assert sim.wait_for_output("no policy has answered observation 0 for", timeout=15), sim.output()
    assert ros.wait_until(lambda: len(clock) >= 5, timeout=10), sim.output()  # observation 0, re-sent
    assert {t_of_clock(m) for m in clock.messages} == {0.0}
    assert "the episode starts" not in sim.output()
    responder = Responder(ros)
    assert sim.wait_for_output("the episode starts (realtime)", timeout=20), sim.output()
    assert ros.wait_until(lambda: t_of_clock(clock.last()) > 0.5, timeout=10), sim.output()
    assert responder.steps[0] == 0


def test_lockstep_warns_when_no_policy_is_answering(ros_env, procs, ros):
    """A lockstep policy that stops answering (e.g. exited) is reported while the sim holds its targets."""
    from test_support.rosclient import Responder

    sim = start_sim(
        procs, ros_env, mode="lockstep", hold_for_policy=True, lockstep_timeout=0.2, missed_deadlines_warn=3,
        policy_wait_warn=30.0, end_on_termination=False,
    )  # fmt: skip
    responder = Responder(ros, lambda step, _obs: hold_targets_until(step, 10))
    lockstep_start(ros, sim, responder)
    warned = sim.wait_for_output("no policy is answering: 3 deadlines in a row missed", timeout=20)
    assert warned, sim.output()
    assert sim.output().count("no policy is answering") == 1  # then every policy_wait_warn (30 s)


def hold_targets_until(step: int, last: int):
    from test_support.rosclient import hold_targets

    return hold_targets() if step < last else None


# ---------------------------------------------------------------------------------------------- targets
def _reference_positions(targets: np.ndarray, steps: int) -> np.ndarray:
    """Headless reference: joint positions after ``steps`` periods of ``targets`` from the flat spawn."""
    from fly_g1_sim.runner import Simulator
    from fly_g1_sim.terrain import make_terrain

    sim = Simulator(make_terrain("flat", None))
    sim.reset(make_terrain("flat", None), speed=0.5, yaw=0.0, seed=0)
    sim.set_gains()
    for _ in range(steps):
        sim.step(targets)
    return sim.sensors().q_sdk.copy()


def test_bad_targets_are_rejected_and_previous_targets_held(ros_env, procs, ros):
    """Lockstep, so the effect is exact: at step 5 only bad targets arrive (wrong length, unknown name, NaN,
    out of range); all four are rejected, the node times out, holds the previous (valid, non-spawn) targets
    and goes on; the state at step 12 is bit-identical to a headless run with those targets throughout."""
    from fly_g1_sim.joints import SDK_JOINT_NAMES
    from test_support.rosclient import Responder, hold_targets, joint_targets

    good = hold_targets()
    good[SDK_JOINT_NAMES.index("left_knee_joint")] += 0.3
    good[SDK_JOINT_NAMES.index("right_elbow_joint")] -= 0.4
    bad_step, last = 5, 12

    def targets_for(step, obs):
        if step == bad_step:
            stamp = obs.header.stamp
            names = list(SDK_JOINT_NAMES)
            nan = good.copy()
            nan[3] = math.nan
            far = good.copy()
            far[7] = 100.0
            return [
                joint_targets(step, stamp, good[:28], names[:28]),
                joint_targets(step, stamp, good, ["bogus_joint", *names[1:]]),
                joint_targets(step, stamp, nan),
                joint_targets(step, stamp, far),
            ]
        return good if step < last else None

    sim = start_sim(procs, ros_env, mode="lockstep", lockstep_timeout=0.3, error_throttle=0.0)
    responder = Responder(ros, targets_for)
    lockstep_start(ros, sim, responder)
    obs = responder.observations
    assert ros.wait_until(lambda: any(abs(t_of(m) - last * PERIOD) < 1e-9 for m in obs.messages), 10), (
        sim.output()
    )
    assert sim.wait_for_output("rejected joint targets (4 so far)", timeout=5), sim.output()
    out = sim.output()
    for needle in (
        "targets need 29 names and positions, got 28 and 28",
        "unknown or repeated joint name 'bogus_joint'",
        "targets contain NaN or inf",
        "position[right_hip_roll_joint] = 100 rad outside [",
    ):
        assert needle in out, needle
    # the node stays alive and keeps publishing (held targets, missed deadlines) after the last answer
    n = len(obs)
    assert ros.wait_until(lambda: len(obs) >= n + 2, timeout=5) and sim.proc.poll() is None, sim.output()
    at_last = next(m for m in obs.messages if abs(t_of(m) - last * PERIOD) < 1e-9)
    np.testing.assert_array_equal(np.asarray(at_last.position), _reference_positions(good, last))


# ---------------------------------------------------------------------------------------------- pause / step
def test_set_pause_stops_sim_time(ros_env, procs, ros):
    from rosgraph_msgs.msg import Clock
    from std_srvs.srv import SetBool

    sim = start_sim(procs, ros_env, mode="realtime", end_on_termination=False)
    clock = ros.collect("/clock", Clock)
    connect(ros, sim, "/clock")
    assert ros.wait_until(lambda: len(clock) >= 10, timeout=10), sim.output()
    res = ros.call(SetBool, f"{NODE}/set_pause", SetBool.Request(data=True), timeout=10)
    assert res.success and res.message == "paused"
    assert wait_quiet(clock, 1.0, timeout=20), "/clock kept coming while paused"
    n, t_paused = len(clock), t_of_clock(clock.last())
    res = ros.call(SetBool, f"{NODE}/set_pause", SetBool.Request(data=False), timeout=10)
    assert res.success and res.message == "running"
    assert ros.wait_until(lambda: len(clock) >= n + 5, timeout=10), "time did not resume"
    resumed = t_of_clock(clock.messages[n])
    assert 0 < resumed - t_paused <= 2 * PERIOD + 1e-9, (t_paused, resumed)  # no sim time passed paused


def test_step_simulation_advances_exactly_n_periods(ros_env, procs, ros):
    from fly_g1_msgs.srv import StepSimulation
    from sensor_msgs.msg import JointState

    sim = start_sim(procs, ros_env, mode="realtime", start_paused=True, end_on_termination=False)
    states = ros.collect("/joint_states", JointState)
    connect(ros, sim, "/joint_states")
    client = ros.node.create_client(StepSimulation, f"{NODE}/step_simulation")
    assert client.wait_for_service(timeout_sec=15), sim.output()
    assert wait_quiet(states, 0.5, timeout=5) and len(states) == 0  # paused from the start: nothing at all
    answered = threading.Event()
    future = client.call_async(StepSimulation.Request(steps=5))
    future.add_done_callback(lambda _f: answered.set())
    assert ros.wait_until(lambda: len(states) >= 5, timeout=20), f"{len(states)} joint_states"
    assert answered.wait(20.0), "~/step_simulation advanced 5 periods but did not answer within 20 s"
    assert wait_quiet(states, 0.5, timeout=10)
    stamps = [t_of(m) for m in states.messages]
    assert len(stamps) == 5, stamps
    np.testing.assert_allclose(stamps, PERIOD * np.arange(1, 6), atol=1e-9)  # t: 0 -> 0.1 s
    res = future.result()
    assert res.success and res.message == "advanced 5 of 5 steps, at step 5", res


def test_step_simulation_zero_waits_for_the_answer_without_stepping(ros_env, procs, ros):
    """Paused lockstep: steps = 0 answers once observation t is answered (at step 0 re-sending it), never
    steps, and at t > 0 re-sends nothing (one observation per step: call t is made exactly once)."""
    from fly_g1_msgs.srv import StepSimulation

    from test_support.rosclient import Responder

    sim = start_sim(procs, ros_env, mode="lockstep", start_paused=True, end_on_termination=False)
    responder = Responder(ros)
    connect(ros, sim, "/joint_states")
    assert ros.wait_for_subscribers(responder.topic, timeout=15), sim.output()
    srv = f"{NODE}/step_simulation"
    res = ros.call(StepSimulation, srv, StepSimulation.Request(steps=0), timeout=20)
    assert res.success and res.message == "at step 0, answered", res
    assert set(responder.steps) == {0}
    res = ros.call(StepSimulation, srv, StepSimulation.Request(steps=3), timeout=20)
    assert res.success and res.message == "advanced 3 of 3 steps, at step 3", res
    res = ros.call(StepSimulation, srv, StepSimulation.Request(steps=0), timeout=20)
    assert res.success and res.message == "at step 3, answered", res
    assert wait_quiet(responder.observations, 0.5, timeout=10)
    steps = [round(t_of(m) / PERIOD) for m in responder.observations.messages]
    assert steps[-3:] == [1, 2, 3] and set(steps[:-3]) == {0}, steps  # paused at 3, observed once each
    assert responder.steps[-3:] == [1, 2, 3]


def test_observation_0_waits_for_the_named_subscriber(ros_env, procs, ros):
    """wait_for_subscriber: ~/step_simulation 0 sends observation 0 only once that node's subscriptions of
    the observation topics are matched, so a late recorder still gets step 0."""
    from fly_g1_msgs.srv import StepSimulation
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    from test_support.rosclient import Responder, RosClient

    listener_name = f"late_listener_{ros_env['ROS_DOMAIN_ID']}"
    sim = start_sim(
        procs,
        ros_env,
        mode="lockstep",
        start_paused=True,
        wait_for_policy=3.0,
        wait_for_subscriber=listener_name,
    )
    responder = Responder(ros)
    connect(ros, sim, "/joint_states")
    assert ros.wait_for_subscribers(responder.topic, timeout=15), sim.output()
    srv = f"{NODE}/step_simulation"
    res = ros.call(StepSimulation, srv, StepSimulation.Request(steps=0), timeout=20)
    assert not res.success and listener_name in res.message, res
    assert responder.answered == 0  # nothing was sent
    with RosClient(ros_env, name=listener_name) as late:
        got = late.collect("/joint_states", JointState)
        for topic, kind in (("/imu", Imu), ("/clock", Clock), ("/fly_g1/odom", Odometry)):
            late.collect(topic, kind)
        for _ in range(5):  # discovery of a new participant can take longer than one wait (3 s) under load
            res = ros.call(StepSimulation, srv, StepSimulation.Request(steps=0), timeout=20)
            if res.success:
                break
        assert res.success and res.message == "at step 0, answered", res
        assert late.wait_until(lambda: len(got) >= 1, timeout=5), sim.output()
        assert round(t_of(got.messages[0]) / PERIOD) == 0  # the first message it got is observation 0


def test_step_simulation_while_running_is_refused(ros_env, procs, ros):
    from fly_g1_msgs.srv import StepSimulation

    start_sim(procs, ros_env, mode="realtime", end_on_termination=False)
    res = ros.call(StepSimulation, f"{NODE}/step_simulation", StepSimulation.Request(steps=5), timeout=15)
    assert not res.success and "not paused" in res.message


# ---------------------------------------------------------------------------------------------- reset
def _reset_setup(ros_env, procs, ros):
    from fly_g1_msgs.msg import EpisodeEvent
    from geometry_msgs.msg import Twist
    from rosgraph_msgs.msg import Clock

    from test_support.rosclient import latched_qos

    sim = start_sim(procs, ros_env, mode="realtime", end_on_termination=False)
    events = ros.collect("/fly_g1/events", EpisodeEvent, latched_qos())
    cmd = ros.collect("/cmd_vel", Twist, latched_qos(1))
    clock = ros.collect("/clock", Clock)
    connect(ros, sim, "/clock", "/fly_g1/events", "/cmd_vel")
    assert ros.wait_until(lambda: len(events) >= 1 and len(cmd) >= 1, timeout=10), sim.output()
    assert ros.wait_until(lambda: len(clock) and t_of_clock(clock.last()) > 0.5, timeout=10)
    return sim, events, cmd, clock


def resets(events) -> int:
    return sum(e.kind == 0 for e in events.messages)  # EpisodeEvent.RESET


def t_of_clock(msg) -> float:
    return msg.clock.sec + 1e-9 * msg.clock.nanosec


def test_reset_applies_condition_and_restarts_time(ros_env, procs, ros):
    from fly_g1_msgs.msg import EpisodeEvent
    from fly_g1_msgs.srv import Reset
    from geometry_msgs.msg import Twist

    from test_support.rosclient import latched_qos

    _sim, events, cmd, clock = _reset_setup(ros_env, procs, ros)
    n_events, t_before = resets(events), t_of_clock(clock.last())
    clock.clear()
    res = ros.call(Reset, f"{NODE}/reset", reset_request("rough", 0.8, 0.05), timeout=20)
    assert res.success, res.message
    assert ros.wait_until(lambda: resets(events) > n_events and len(clock) >= 3, timeout=5)
    ev = [e for e in events.messages if e.kind == EpisodeEvent.RESET][-1]
    assert ev.terrain == "rough"
    assert ev.speed == pytest.approx(0.8) and ev.yaw_offset == pytest.approx(0.05)
    assert ev.step == 0 and ev.time == 0.0
    times = [t_of_clock(m) for m in clock.messages]
    assert 0.0 in times, times[:5]
    after = times[times.index(0.0) :]
    assert after == sorted(after) and after[-1] < t_before, (t_before, after[:5])
    # /cmd_vel is latched: a subscriber that joins after the reset still gets linear.x 0.8
    late = ros.collect("/cmd_vel", Twist, latched_qos(1))
    assert ros.wait_until(lambda: len(late) >= 1, timeout=10), "no latched /cmd_vel"
    assert late.last().linear.x == pytest.approx(0.8) and cmd.last().linear.x == pytest.approx(0.8)


def test_bad_reset_is_refused_and_changes_nothing(ros_env, procs, ros):
    from fly_g1_msgs.srv import Reset

    sim, events, cmd, clock = _reset_setup(ros_env, procs, ros)
    n_events, n_cmd = resets(events), len(cmd)
    for args, needle in (
        (("mars", 0.5, 0.0), "unknown terrain 'mars'"),
        (("flat", math.nan, 0.0), "speed = nan m/s outside [-2, 2] m/s"),
        (("flat", 0.5, 10.0), "yaw_offset = 10 rad outside [-3.14, 3.14] rad"),
    ):
        clock.clear()
        res = ros.call(Reset, f"{NODE}/reset", reset_request(*args), timeout=10)
        assert not res.success and needle in res.message, (args, res.message)
        assert ros.wait_until(lambda: len(clock) >= 5, timeout=10), args  # the sim ran on after it
        assert resets(events) == n_events, args
        assert len(cmd) == n_cmd, args
        times = [t_of_clock(m) for m in clock.messages]
        assert len(times) >= 5 and times == sorted(times) and times[0] > 0.5, (args, times[:5])
    assert sim.proc.poll() is None


# ---------------------------------------------------------------------------------------------- lockstep
def test_lockstep_advances_only_when_answered(ros_env, procs, ros):
    from test_support.rosclient import Responder

    sim = start_sim(procs, ros_env, mode="lockstep", lockstep_timeout=30.0, end_on_termination=False)
    responder = Responder(ros)
    lockstep_start(ros, sim, responder)
    obs = responder.observations
    ros.wait_until(lambda: responder.answered >= 100, timeout=10)
    responder.enabled = False
    assert wait_quiet(obs, 0.5, timeout=10)  # the node now waits (30 s) for the answer to its last one
    items = obs.items
    seen = sorted({round(t_of(m) / PERIOD) for _, m in items})
    answered = sorted(set(responder.steps))
    assert len(answered) >= 20 and answered == list(range(len(answered))), answered[:10]
    assert seen == list(range(len(answered) + 1)), (seen[-3:], answered[-3:])  # one per answer, +1
    # speed is measured in benchmarks/bench_ros.py, not asserted here (it depends on machine load)


def test_lockstep_without_responder_holds_and_counts_missed_deadlines(ros_env, procs, ros):
    from sensor_msgs.msg import JointState

    sim = start_sim(
        procs, ros_env, mode="lockstep", lockstep_timeout=0.2, wait_for_policy=0.0, stats_period=1.0
    )
    states = ros.collect("/joint_states", JointState)
    connect(ros, sim, "/joint_states")
    assert ros.wait_until(lambda: len(states) >= 6, timeout=10), sim.output()
    items = states.items
    gaps = np.diff([t for t, _ in items])
    # one period per lockstep_timeout (0.2 s), not 50 Hz; receipt times of single messages can bunch
    # under load, so the mean spacing is checked
    assert gaps.mean() > 0.15, gaps
    stamps = [t_of(m) for _, m in items]
    np.testing.assert_allclose(np.diff(stamps), PERIOD, atol=1e-9)
    assert sim.wait_for_output("lockstep: step", timeout=5), sim.output()
    counts = re.findall(r"missed deadlines (\d+) of (\d+)", sim.output())
    missed, ticks = (int(v) for v in counts[-1])
    assert ticks >= 3 and missed == ticks, counts


# ---------------------------------------------------------------------------------------------- episode
def test_hold_targets_terminate_by_orientation_and_exit(ros_env, procs, ros):
    """Lockstep with the responder (hold targets): the robot tips over at ~1.4 s -> TERMINATION
    "orientation" before max_steps; exit_when_done makes the process exit with 0."""
    from fly_g1_msgs.msg import EpisodeEvent

    from test_support.rosclient import Responder, latched_qos

    sim = start_sim(
        procs, ros_env, mode="lockstep", lockstep_timeout=30.0, max_steps=200, exit_when_done=True
    )
    events = ros.collect("/fly_g1/events", EpisodeEvent, latched_qos())
    responder = Responder(ros)
    lockstep_start(ros, sim, responder)
    assert ros.wait_until(lambda: any(e.kind != EpisodeEvent.RESET for e in events.messages), 15), (
        sim.output()
    )
    end = next(e for e in events.messages if e.kind != EpisodeEvent.RESET)
    assert end.kind == EpisodeEvent.TERMINATION and end.reason == "orientation", end
    assert 1.0 < end.time < 2.0 and end.step == round(end.time / PERIOD), end
    assert sim.proc.wait(timeout=10) == 0, sim.output()
    assert "Traceback" not in sim.output(), sim.output()


def test_max_steps_ends_with_insufficient_progress_and_exit(ros_env, procs, ros):
    from fly_g1_msgs.msg import EpisodeEvent

    sim, events = start_episode_watched(procs, ros_env, ros, max_steps=40, exit_when_done=True)
    assert ros.wait_until(lambda: len(events) >= 2, timeout=15), sim.output()
    kinds = [e.kind for e in events.messages]
    assert kinds == [EpisodeEvent.RESET, EpisodeEvent.INSUFFICIENT_PROGRESS], kinds
    end = events.messages[-1]
    assert end.step == 40 and "steps=40" in end.reason, end
    assert sim.proc.wait(timeout=10) == 0, sim.output()
    assert "Traceback" not in sim.output(), sim.output()


def test_max_steps_ends_episode_when_termination_does_not(ros_env, procs, ros):
    """end_on_termination:=false keeps a fallen robot running, but max_steps still ends the episode."""
    from fly_g1_msgs.msg import EpisodeEvent

    sim, events = start_episode_watched(
        procs, ros_env, ros, max_steps=90, end_on_termination=False, exit_when_done=True
    )
    ended = sim.wait_for_output("episode over", timeout=8)  # 90 periods = 1.8 s (tips over at ~1.4 s)
    # The log line can come before DDS delivers the last events (CI once read them too early): wait for
    # the final event itself; the sim stays up 1 s after the end for exactly this.
    final = EpisodeEvent.INSUFFICIENT_PROGRESS
    delivered = ros.wait_until(lambda: any(e.kind == final for e in events.messages), timeout=10)
    kinds = [e.kind for e in events.messages]
    assert ended and delivered, f"no episode end at max_steps=90; events {kinds}\n{sim.output()}"
    assert EpisodeEvent.TERMINATION in kinds, kinds
    assert sim.proc.wait(timeout=10) == 0, sim.output()


# ---------------------------------------------------------------------------------------------- shutdown
def test_sigint_shuts_down_cleanly(ros_env, procs):
    sim = start_sim(procs, ros_env, mode="realtime")
    # past the orientation termination (~1.4 s): the loop keeps publishing the held state
    assert sim.wait_for_output("episode over", 60), sim.output()
    sim.proc.send_signal(signal.SIGINT)
    assert sim.proc.wait(timeout=10) == 0, sim.output()
    assert "Traceback" not in sim.output(), sim.output()


STOPS = 15
"""Start-stop cycles of the teardown soak."""


@pytest.mark.slow
def test_many_sigint_stops_all_exit_cleanly(ros_env, procs):
    """sim_node started and stopped with SIGINT STOPS times, in both modes and at different moments of its
    loop (just ready, running, after the episode's end): every exit status is 0, no traceback, no crash
    (-11: a segfault), no hang."""
    import subprocess
    import time

    statuses = []
    for k in range(STOPS):
        mode = ("realtime", "lockstep")[k % 2]
        sim = start_sim(procs, ros_env, mode=mode)
        time.sleep((0.0, 0.3, 1.0, 1.3, 2.0)[k % 5])  # realtime falls at ~1.4 s: before, at and after it
        sim.proc.send_signal(signal.SIGINT)
        try:
            status = sim.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:  # a hang is a failure too; the fixture kills it
            status = None
        statuses.append(status)
        out = sim.output()
        assert status == 0, (
            f"stop {k + 1} of {STOPS} ({mode}): exit status {status}; statuses {statuses}\n{out}"
        )
        assert "Traceback" not in out and "Segmentation" not in out, out
    assert statuses == [0] * STOPS


# ---------------------------------------------------------------------------------------------- perturbation
def test_perturbation_parameters_apply_at_every_reset_and_a_bad_one_stops_the_node(ros_env, procs, ros):
    from fly_g1_msgs.msg import EpisodeEvent
    from fly_g1_msgs.srv import Reset

    from test_support.rosclient import latched_qos

    events = ros.collect("/fly_g1/events", EpisodeEvent, latched_qos())
    sim = start_sim(procs, ros_env, mode="lockstep", start_paused=True, payload_mass=5.0, obs_latency=1)
    assert "perturbation=payload_mass=5.0 obs_latency=1" in sim.output(), sim.output()
    mass = re.search(r"mass=([0-9.]+) kg", sim.output())
    assert mass and float(mass.group(1)) == pytest.approx(34.343 + 5.0, abs=1e-3), sim.output()
    connect(ros, sim, "/fly_g1/events")
    res = ros.call(Reset, f"{NODE}/reset", reset_request("rough", 0.5, 0.0), timeout=20)
    assert res.success, res.message
    assert ros.wait_until(lambda: resets(events) >= 2, timeout=10), sim.output()
    reasons = [e.reason for e in events.messages if e.kind == EpisodeEvent.RESET]
    assert all("perturbation: payload_mass=5.0 obs_latency=1" in r for r in reasons), reasons
    bad = procs.start(
        ["ros2", "run", "fly_g1_sim", "sim_node", "--ros-args", "-p", "friction_scale:=-1.0"], ros_env
    )
    bad.proc.wait(timeout=30)
    assert "bad parameter: friction_scale = -1 outside (0, 10]" in bad.output(), bad.output()
