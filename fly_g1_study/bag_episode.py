"""One recorded episode bag -> a study row and the episode arrays of :mod:`fly_g1_study.records`.

A bag of one episode (``ros2 bag record`` of the running graph) holds: /joint_states (29 positions,
velocities, efforts; stamp = sim time, state k at step round(stamp x 50 Hz)), /fly_g1/odom (base pose,
twist in the body frame), /fly_g1/joint_targets (targets of call ``step``), /fly_g1/core_state (t_graph
only: class/group means, ``z_norm``, action of call ``step``) and /fly_g1/events (the RESET event with the
condition, then the final TERMINATION / SUCCESS / INSUFFICIENT_PROGRESS event). The controller comes from
``custom_data`` in metadata.yaml (``controller``, ``reset_h``), defaulting to ``t_graph`` if core states were
recorded, else ``reference``.

Arrays not in a bag (``observation``) are NaN-filled; the bag's z record is ``z_norm`` (S,), not ``z``.
Metrics are recomputed from the states with :func:`fly_g1_sim.episode.episode_metrics`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.bag.episode_events import (
    TERMINATION,
    episode_span,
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


def read_bag_episode(path: str | Path, hz: float = 50.0) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(row, arrays) of the single-episode bag at ``path``; RecordError naming the bag when incomplete."""
    try:
        decode = MessageDecoder()
    except ImportError as exc:
        raise records.RecordError(str(exc)) from exc
    from fly_g1_sim.bag import BagError
    from fly_g1_sim.bag.reader import open_bag

    path = Path(path)
    try:
        bag = open_bag(path)
        custom = bag.custom_data
        events, js, od, tg, cs = [], {}, {}, {}, {}
        topics = {TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_TARGETS, TOPIC_CORE_STATE}
        scans: list = []
        for msg in bag.messages(topics, scans):
            if msg.topic == TOPIC_EVENTS:
                events.append(decode("EpisodeEvent", msg.data))
            elif msg.topic == TOPIC_JOINT_STATES:
                m = decode("JointState", msg.data)
                js[stamp_step(m.header.stamp, hz)] = m
            elif msg.topic == TOPIC_ODOM:
                m = decode("Odometry", msg.data)
                od[stamp_step(m.header.stamp, hz)] = m
            elif msg.topic == TOPIC_TARGETS:
                m = decode("JointTargets", msg.data)
                tg[int(m.step)] = np.asarray(m.position)
            else:
                m = decode("CoreState", msg.data)
                cs[int(m.step)] = m
        reset, end = episode_span(events, path)
    except BagError as exc:
        raise records.RecordError(str(exc)) from exc
    if end is not None:
        steps, incomplete = int(end.step), ""
    else:
        per_call = (tg, cs) if cs else (tg,)
        steps = recorded_steps(set(js) & set(od), *per_call)
        incomplete = incomplete_reason(steps, (f"{s.path.name}: {s.problem}" for s in scans if s.problem))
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
        arrays["class_means"] = _dense(
            {k: m.class_means for k, m in cs.items()}, steps, 3, TOPIC_CORE_STATE, path
        )
        width = len(next(iter(cs.values())).group_means)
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
    row = _row(path, controller, intervention, reset, end, arrays, steps, incomplete)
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
