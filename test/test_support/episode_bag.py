"""A synthetic one-episode bag in the recorder's layout (no DDS): what sim_node, policy_node and
intervention_node publish for ``steps`` policy calls, written with the project's BagWriter.

States k = 0..steps are stamped k / 50 Hz (/joint_states, /fly_g1/odom: the base moves 1 cm per call),
targets of calls 0..steps-1 carry their step; /fly_g1/events holds the RESET, the given intervention
events and (unless ``end_kind`` is None) the final event at ``steps``. Messages are written in time order,
in chunks of ``chunk_size`` bytes, so cutting the file keeps a prefix of the episode.
"""

from __future__ import annotations

from pathlib import Path

from fly_g1_sim import events

HZ = 50.0
TERRAIN, SPEED, YAW, SEED = "flat", 0.5, 0.0, 0
INSUFFICIENT_PROGRESS = events.EpisodeEvent.INSUFFICIENT_PROGRESS


def write_episode_bag(
    path: Path,
    steps: int,
    *,
    controller: str = "t_graph",
    end_kind: int | None = INSUFFICIENT_PROGRESS,
    interventions: tuple[tuple[int, str, int], ...] = (),
    custom: dict[str, str] | None = None,
    chunk_size: int = 8192,
    second_sender_from: int | None = None,
    resets_before: tuple[float, ...] = (),
) -> Path:
    """Write the bag directory ``path``; ``interventions`` are (kind INTERVENTION_START | _END, name, step);
    from step ``second_sender_from`` on a second sender (header.frame_id) also answers every call; before
    the episode, one episode per speed of ``resets_before`` reset again before its step 1 (its RESET,
    observation 0 and the answer to it). Returns the path of its MCAP file."""
    from fly_g1_msgs.msg import EpisodeEvent, JointTargets
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from fly_g1_sim import joints
    from fly_g1_sim.bag.writer import BagWriter, WriterOptions
    from fly_g1_sim.bridge import (
        TOPIC_EVENTS,
        TOPIC_JOINT_STATES,
        TOPIC_ODOM,
        TOPIC_TARGETS,
        episode_event,
        sec_to_stamp,
    )

    def event(kind: int, reason: str, step: int, speed: float = SPEED):
        return episode_event(EpisodeEvent, kind, reason, TERRAIN, speed, YAW, SEED, step, step / HZ)

    n = joints.NUM_JOINTS
    meta = {"controller": controller, **(custom or {})}
    with BagWriter(path, WriterOptions(chunk_size=chunk_size), meta) as w:
        w.add_topic(TOPIC_EVENTS, "fly_g1_msgs/msg/EpisodeEvent")
        w.add_topic(TOPIC_JOINT_STATES, "sensor_msgs/msg/JointState")
        w.add_topic(TOPIC_ODOM, "nav_msgs/msg/Odometry")
        w.add_topic(TOPIC_TARGETS, "fly_g1_msgs/msg/JointTargets")
        log_ns = 10**9

        def put(topic: str, msg) -> None:
            nonlocal log_ns
            log_ns += 1000
            w.write(topic, serialize_message(msg), log_ns)

        for speed in resets_before:
            put(TOPIC_EVENTS, event(0, "", 0, speed))
            js = JointState(name=list(joints.SDK_JOINT_NAMES), position=[0.0] * n, velocity=[0.0] * n)
            js.effort = [0.0] * n
            put(TOPIC_JOINT_STATES, js)
            tg = JointTargets(step=0, name=list(joints.SDK_JOINT_NAMES), position=[0.0] * n)
            put(TOPIC_TARGETS, tg)
        put(TOPIC_EVENTS, event(0, "", 0))
        marks = {step: (kind, name) for kind, name, step in interventions}
        for k in range(steps + 1):
            if k in marks:
                put(TOPIC_EVENTS, event(marks[k][0], marks[k][1], k))
            js = JointState(
                name=list(joints.SDK_JOINT_NAMES),
                position=[0.001 * k] * n,
                velocity=[0.0] * n,
                effort=[0.0] * n,
            )
            sec_to_stamp(k / HZ, js.header.stamp)
            put(TOPIC_JOINT_STATES, js)
            od = Odometry()
            od.header.stamp = js.header.stamp
            od.pose.pose.position.x, od.pose.pose.position.z = 0.01 * k, 0.75
            od.pose.pose.orientation.w = 1.0
            od.twist.twist.linear.x = 0.5
            put(TOPIC_ODOM, od)
            if k < steps:
                tg = JointTargets(step=k, name=list(joints.SDK_JOINT_NAMES), position=[0.001 * k] * n)
                tg.header.stamp = js.header.stamp
                put(TOPIC_TARGETS, tg)
                if second_sender_from is not None and k >= second_sender_from:
                    tg.header.frame_id = "/policy_node pid 2"
                    put(TOPIC_TARGETS, tg)
        if end_kind is not None:
            put(TOPIC_EVENTS, event(end_kind, "", steps))
    return path / f"{path.name}_0.mcap"


def truncate_half(mcap: Path) -> int:
    """Cut the file at half its size (what a copy interrupted half-way leaves); returns the new size."""
    size = mcap.stat().st_size // 2
    with open(mcap, "r+b") as fh:
        fh.truncate(size)
    return size
