"""Recorded episode bags -> study rows and the episode arrays of :mod:`fly_g1_study.records`.

A bag (``ros2 bag record`` of the running graph) holds one episode or several episodes of one live graph
(the study's ROS back end: a graph per group of runs, ``~/reset`` between episodes). Per episode:
/joint_states (29 positions, velocities, efforts; stamp = sim time, state k at step round(stamp x 50 Hz)),
/fly_g1/odom (base pose, twist in the body frame), /fly_g1/joint_targets (targets of call ``step``),
/fly_g1/core_state (t_graph only: class/group means, ``z_norm``, action of call ``step``) and
/fly_g1/events (the RESET event with the condition, then the final TERMINATION / SUCCESS /
INSUFFICIENT_PROGRESS event). The controller comes from ``custom_data`` in metadata.yaml (``controller``,
``reset_h``), defaulting to ``t_graph`` if core states were recorded, else ``reference``.

:func:`split_episodes` cuts a bag's messages into its episodes (rules there); :func:`read_bag_episodes`
turns each into (row, arrays), :func:`read_bag_episode` reads a bag of exactly one episode.
Arrays not in a bag (``observation``) are NaN-filled; the bag's z record is ``z_norm`` (S,), not ``z``.
Metrics are recomputed from the states with :func:`fly_g1_sim.episode.episode_metrics`.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.bag.episode_events import (
    ENDINGS,
    RESET,
    TERMINATION,
    incomplete_reason,
    intervention_label,
    intervention_periods,
    recorded_steps,
    stamp_step,
)
from fly_g1_sim.bridge import (
    TOPIC_CORE_STATE,
    TOPIC_EVENTS,
    TOPIC_JOINT_STATES,
    TOPIC_ODOM,
    TOPIC_TARGETS,
    MessageDecoder,
)
from fly_g1_sim.episode import episode_metrics, heading_frame_velocity, load_protocol
from fly_g1_sim.terrain import make_terrain
from fly_g1_study import records
from fly_g1_study.metrics import quat_yaw


def _rotate(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (N, 3) vectors by (N, 4) unit quaternions (body -> world)."""
    w, u = q_wxyz[:, :1], q_wxyz[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _dense(by_step: dict[int, np.ndarray], n: int, width: int, what: str, where: Path) -> np.ndarray:
    missing = [k for k in range(n) if k not in by_step]
    if missing:
        raise records.RecordError(f"bag {where}: {what} lacks steps {missing[:5]} ({len(missing)} missing)")
    return np.stack([np.asarray(by_step[k], dtype=np.float64).reshape(width) for k in range(n)])


STREAMS = (TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_TARGETS, TOPIC_CORE_STATE)
"""The per-call topics, each published by one node once per observation or call."""


@dataclass
class EpisodeMessages:
    """The decoded messages of one episode of a bag: its events (the RESET first) and, per per-call
    topic (:data:`STREAMS`), the messages by policy step (the last one recorded at a step wins)."""

    events: list[Any]
    by_step: dict[str, dict[int, Any]] = field(default_factory=lambda: {t: {} for t in STREAMS})
    target_sources: set[str] = field(default_factory=set)
    """The senders (``header.frame_id``) of the episode's /fly_g1/joint_targets; two: a second policy."""

    @property
    def reset(self) -> Any:
        return self.events[0]

    @property
    def never_stepped(self) -> bool:
        """No final event and no per-call message past observation 0: the episode made no step (with a
        RESET after it: reset again before its step 1, e.g. by a burst of ~/reset calls)."""
        return self.end is None and all(max(run, default=0) == 0 for run in self.by_step.values())

    @property
    def end(self) -> Any | None:
        """The first final event, or None when the bag ends before the episode does."""
        return next((e for e in self.events if e.kind in ENDINGS), None)


def message_step(topic: str, msg: Any, hz: float) -> int:
    """The policy step of a per-call message: the observation's stamp x ``hz`` for /joint_states and
    /fly_g1/odom, the call's ``step`` field for /fly_g1/joint_targets and /fly_g1/core_state."""
    if topic in (TOPIC_JOINT_STATES, TOPIC_ODOM):
        return stamp_step(msg.header.stamp, hz)
    return int(msg.step)


def split_episodes(
    messages: Iterable[tuple[str, Any]], where: str | Path, hz: float = 50.0
) -> list[EpisodeMessages]:
    """Cut a bag's decoded messages ``(topic, message)``, in bag order, into its episodes.

    Rules: each RESET event on /fly_g1/events starts the next episode; every other event belongs to the
    episode of the latest RESET before it (events before the first RESET are dropped). A per-call topic has
    one publisher, whose messages the recorder receives and writes in publication order, and within an
    episode its steps never go down (observation 0 may be sent more than once), so a topic's runs of
    non-decreasing steps are its episodes in order. When a topic has as many runs as there are episodes,
    the n-th run is episode n's, whatever the order across topics. It has fewer when an episode was reset
    again before its step 1 (its observation 0 then runs on into the next episode's run; a burst of resets
    leaves many such) or lost all its messages: then each run goes to the episode of the latest RESET
    before its first step past 0 in bag order (before its first message if it has none), kept in order and
    leaving room for the runs after it; an episode without a run has no per-call messages. The senders of
    the targets (``header.frame_id``) go to :attr:`EpisodeMessages.target_sources`. RecordError
    naming ``where`` when the bag holds no RESET, when a topic has more runs than there are episodes, or
    when a run reaches past the final step of its episode (a run matched to the wrong episode).
    """
    episodes: list[EpisodeMessages] = []
    reset_at: list[int] = []  # bag position of each RESET
    runs: dict[str, list[dict[int, Any]]] = {t: [] for t in STREAMS}
    sources: list[set[str]] = []  # per /fly_g1/joint_targets run: its senders
    anchors: dict[str, list[int]] = {t: [] for t in STREAMS}  # bag position that places each run
    last: dict[str, int] = {}
    for position, (topic, msg) in enumerate(messages):
        if topic == TOPIC_EVENTS:
            if msg.kind == RESET:
                episodes.append(EpisodeMessages([msg]))
                reset_at.append(position)
            elif episodes:
                episodes[-1].events.append(msg)
            continue
        if topic not in runs:
            continue
        step = message_step(topic, msg, hz)
        if topic not in last or step < last[topic]:
            runs[topic].append({})
            anchors[topic].append(position)
            if topic == TOPIC_TARGETS:
                sources.append(set())
        elif step > 0 and last[topic] == 0:
            anchors[topic][-1] = position  # the run's first step past 0
        last[topic] = step
        runs[topic][-1][step] = msg
        if topic == TOPIC_TARGETS:
            sources[-1].add(str(getattr(getattr(msg, "header", None), "frame_id", "")))
    if not episodes:
        raise records.RecordError(f"bag {where}: no RESET event on {TOPIC_EVENTS}")
    for topic, topic_runs in runs.items():
        if len(topic_runs) > len(episodes):
            raise records.RecordError(
                f"bag {where}: {topic} holds {len(topic_runs)} episodes, "
                f"{TOPIC_EVENTS} {len(episodes)} RESET events"
            )
        for r, (k, run) in enumerate(zip(_run_episodes(anchors[topic], reset_at), topic_runs, strict=True)):
            end = episodes[k].end
            if end is not None and max(run) > int(end.step):
                raise records.RecordError(
                    f"bag {where}: {topic} of episode {k} reaches step {max(run)}, past its end at {end.step}"
                )
            episodes[k].by_step[topic] = run
            if topic == TOPIC_TARGETS:
                episodes[k].target_sources = sources[r]
    return episodes


def _run_episodes(anchors: list[int], reset_at: list[int]) -> list[int]:
    """The episode of each of a topic's runs (:func:`split_episodes`' rules): ``anchors`` the bag position
    placing each run, ``reset_at`` the bag position of each episode's RESET."""
    n, total = len(anchors), len(reset_at)
    if n == total:
        return list(range(n))
    out: list[int] = []
    for r, anchor in enumerate(anchors):
        k = bisect.bisect_left(reset_at, anchor) - 1  # the latest RESET before the anchor
        low, high = (out[-1] + 1 if out else 0), total - (n - r)
        out.append(min(max(k, low), high))
    return out


def _lean(msg: Any) -> Any:
    """``msg`` without its joint names (not part of the record; a group bag's episodes stay in memory
    until the bag is split)."""
    if hasattr(msg, "name") and isinstance(msg.name, list | tuple):
        msg.name = []
    return msg


def _decoded(path: Path, decode: Any, hz: float) -> tuple[dict[str, str], list[EpisodeMessages], list[str]]:
    """(custom_data, episodes, problems of the bag's files) of the bag at ``path``."""
    from fly_g1_sim.bag import BagError
    from fly_g1_sim.bag.reader import open_bag

    types = {
        TOPIC_EVENTS: "EpisodeEvent",
        TOPIC_JOINT_STATES: "JointState",
        TOPIC_ODOM: "Odometry",
        TOPIC_TARGETS: "JointTargets",
        TOPIC_CORE_STATE: "CoreState",
    }
    try:
        bag = open_bag(path)
        scans: list = []
        messages = ((m.topic, _lean(decode(types[m.topic], m.data))) for m in bag.messages(set(types), scans))
        episodes = split_episodes(messages, path, hz)
        custom = bag.custom_data
    except BagError as exc:
        raise records.RecordError(str(exc)) from exc
    return custom, episodes, [f"{s.path.name}: {s.problem}" for s in scans if s.problem]


def read_bag_episodes(
    path: str | Path, hz: float = 50.0
) -> list[tuple[dict[str, Any], dict[str, np.ndarray]] | records.RecordError]:
    """Per episode of the bag at ``path``, in order: (row, arrays), or the RecordError of an episode that
    cannot be read (a step missing inside it); RecordError for the whole bag when it cannot be split.
    An episode reset again before its step 1 (:attr:`EpisodeMessages.never_stepped`, a later RESET in the
    bag) made no policy call and is left out."""
    try:
        decode = MessageDecoder()
    except ImportError as exc:
        raise records.RecordError(str(exc)) from exc
    path = Path(path)
    custom, episodes, problems = _decoded(path, decode, hz)
    out: list[tuple[dict[str, Any], dict[str, np.ndarray]] | records.RecordError] = []
    for k, ep in enumerate(episodes):
        if k < len(episodes) - 1 and ep.never_stepped:
            continue
        where = f"{path} (episode {k})" if len(episodes) > 1 else str(path)
        try:
            out.append(_episode(ep, custom, problems, Path(where), path, hz))
        except records.RecordError as exc:
            out.append(exc)
    return out


def read_bag_episode(path: str | Path, hz: float = 50.0) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(row, arrays) of the single-episode bag at ``path``; RecordError naming the bag when it holds more
    episodes or its episode is incomplete inside."""
    episodes = read_bag_episodes(path, hz)
    if len(episodes) != 1:
        raise records.RecordError(f"bag {path}: holds {len(episodes)} episodes (RESET events), not one")
    (episode,) = episodes
    if isinstance(episode, records.RecordError):
        raise episode
    return episode


def _episode(
    ep: EpisodeMessages, custom: dict[str, str], problems: list[str], where: Path, bag: Path, hz: float
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(row, arrays) of one split episode; ``problems``: what the bag's files report, for an episode
    the bag ends inside."""
    js, od = ep.by_step[TOPIC_JOINT_STATES], ep.by_step[TOPIC_ODOM]
    tg = {k: np.asarray(m.position) for k, m in ep.by_step[TOPIC_TARGETS].items()}
    cs = ep.by_step[TOPIC_CORE_STATE]
    reset, end, events = ep.reset, ep.end, ep.events
    path = where  # names the episode in errors
    if len(ep.target_sources) > 1:
        raise records.RecordError(
            f"bag {path}: {TOPIC_TARGETS} of the episode come from {len(ep.target_sources)} senders "
            f"({', '.join(sorted(repr(s) for s in ep.target_sources))}): a second policy ran on the graph"
        )
    if end is not None:
        steps, incomplete = int(end.step), ""
    else:
        per_call = (tg, cs) if cs else (tg,)
        steps = recorded_steps(set(js) & set(od), *per_call)
        incomplete = incomplete_reason(steps, problems)
        if steps < 1:
            raise records.RecordError(f"bag {path}: holds no complete policy call ({incomplete})")
    n = steps + 1
    q = _dense({k: m.position for k, m in js.items()}, n, joints.NUM_JOINTS, TOPIC_JOINT_STATES, path)
    qd = _dense({k: m.velocity for k, m in js.items()}, n, joints.NUM_JOINTS, TOPIC_JOINT_STATES, path)
    effort = _dense({k: m.effort for k, m in js.items()}, n, joints.NUM_JOINTS, TOPIC_JOINT_STATES, path)
    pose = {k: m.pose.pose for k, m in od.items()}
    twist = {k: m.twist.twist for k, m in od.items()}
    pos = _dense(
        {k: [p.position.x, p.position.y, p.position.z] for k, p in pose.items()}, n, 3, TOPIC_ODOM, path
    )
    quat = _dense(
        {k: [p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z] for k, p in pose.items()},
        n,
        4,
        TOPIC_ODOM,
        path,
    )
    v_body = _dense(
        {k: [t.linear.x, t.linear.y, t.linear.z] for k, t in twist.items()}, n, 3, TOPIC_ODOM, path
    )
    w_body = _dense(
        {k: [t.angular.x, t.angular.y, t.angular.z] for k, t in twist.items()}, n, 3, TOPIC_ODOM, path
    )
    targets = _dense(tg, steps, joints.NUM_JOINTS, TOPIC_TARGETS, path)
    lin_world = _rotate(quat, v_body)
    terrain = make_terrain(reset.terrain, int(reset.seed) or None)
    hrel = pos[:, 2] - terrain.ground_height(pos[:, 0], pos[:, 1])
    time = np.array([k / hz for k in range(n)])
    arrays: dict[str, np.ndarray] = {
        "time": time,
        "base_pos": pos,
        "base_quat": quat,
        "base_lin_vel": lin_world,
        "base_ang_vel": w_body,
        "q": q,
        "qd": qd,
        "height_above_ground": hrel,
        "observation": np.full((steps, 82), np.nan),
        "targets": targets,
        "actuator_force": effort[1:],
    }
    controller = custom.get("controller") or ("t_graph" if cs else "reference")
    if cs:
        arrays["raw_action"] = _dense(
            {k: m.action for k, m in cs.items()}, steps, joints.NUM_POLICY_JOINTS, TOPIC_CORE_STATE, path
        )
        first = next(iter(cs.values()))  # widths: the checkpoint's classes (DN, IN, MN; GRU: one) and groups
        arrays["class_means"] = _dense(
            {k: m.class_means for k, m in cs.items()}, steps, len(first.class_means), TOPIC_CORE_STATE, path
        )
        width = len(first.group_means)
        arrays["group_means"] = _dense(
            {k: m.group_means for k, m in cs.items()}, steps, width, TOPIC_CORE_STATE, path
        )
        arrays["z_norm"] = np.array([float(cs[k].z_norm) for k in range(steps)])
    else:
        arrays["raw_action"] = np.full((steps, joints.NUM_JOINTS), np.nan)
    periods = intervention_periods(events, steps)
    intervention = intervention_label(
        periods, custom.get("reset_h", "false").lower() == "true", custom.get("intervention", "")
    )
    row = _row(bag, controller, intervention, reset, end, arrays, steps, incomplete)
    row["interventions"] = [str(p) for p in periods]
    return row, arrays


def _row(
    path: Path,
    controller: str,
    intervention: str,
    reset: Any,
    end: Any | None,
    arrays: dict,
    steps: int,
    incomplete: str,
) -> dict:
    """The study row of a bag's episode of ``steps`` calls (``end`` None: incomplete, see ``incomplete``)."""
    protocol = load_protocol()
    term = end.reason if end is not None and end.kind == TERMINATION else None
    term_time = float(end.time) if term else None
    yaw = quat_yaw(arrays["base_quat"][1:])
    planar = heading_frame_velocity(arrays["base_lin_vel"][1:], yaw)
    m = episode_metrics(arrays["base_pos"], planar, term, term_time, steps, float(reset.speed), protocol)
    return {
        "run_id": records.run_id(
            controller, intervention, reset.terrain, float(reset.speed), float(reset.yaw_offset)
        ),
        "controller": controller,
        "intervention": intervention,
        "terrain": reset.terrain,
        "terrain_seed": int(reset.seed),
        "speed": float(reset.speed),
        "yaw_offset": float(reset.yaw_offset),
        "success": bool(m.success) and not incomplete,
        "terminated": bool(m.terminated),
        "termination_type": term or "",
        "termination_time": term_time,
        "steps": steps,
        "forward_displacement": m.forward_displacement,
        "lateral_displacement": m.lateral_displacement,
        "velocity_rmse": m.velocity_rmse,
        "required_displacement": m.required_displacement,
        "backend": "ros",
        "wall_s": None,
        "bag": str(path),
        "complete": not incomplete,
        "incomplete": incomplete,
    }
