"""Exact replay (the study's "exact replays"): re-simulate a recorded episode and compare it with its bag.

The bag of one episode holds its condition in the /fly_g1/events RESET event (terrain, speed, yaw_offset,
seed), its controller in metadata.yaml ``custom_data`` (``controller``, optional ``checkpoint`` and
``reset_h``: record with ``ros2 bag record ... --custom-data controller=t_graph``), the joint positions of
every step on /joint_states (step = round(stamp x 50 Hz)), the base pose on /fly_g1/odom and the final
event (termination, success or insufficient progress, with its step). The condition is re-run headless
with :func:`fly_g1_sim.runner.run_episode` for the recorded number of steps; the lockstep graph is
bit-identical to it, so every comparison is exact equality (no tolerance).

A bag that ends before its episode (no final event: truncated, reindexed, stopped early) is an incomplete
episode: it is re-run for the steps the bag holds in full and compared on those; the ending is not compared
(the bag does not say it), and the check says the episode is incomplete.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.episode_events import (
    TERMINATION,
    episode_span,
    incomplete_reason,
    recorded_steps,
    stamp_step,
)
from fly_g1_sim.bag.reader import open_bag
from fly_g1_sim.bridge import TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM, MessageDecoder


@dataclass
class RecordedEpisode:
    """What a bag says about its episode."""

    controller: str
    checkpoint: str
    reset_h: bool
    terrain: str
    speed: float
    yaw_offset: float
    seed: int
    steps: int
    ending: int
    """Final event kind (1 termination, 2 success, 3 insufficient progress; 0 for an incomplete episode)."""
    reason: str
    q: dict[int, np.ndarray]
    """Step -> (29,) joint positions [rad], SDK order."""
    base_pos: dict[int, np.ndarray] = field(default_factory=dict)
    """Step -> (3,) world base position [m] (from /fly_g1/odom, if recorded)."""
    incomplete: str = ""
    """Why the episode is incomplete ('' when the bag holds its final event)."""

    @property
    def complete(self) -> bool:
        return not self.incomplete


@dataclass
class ReplayCheck:
    """The comparison: ``ok`` when every item of ``mismatches`` is absent."""

    episode: RecordedEpisode
    steps_replayed: int
    compared_states: int
    mismatches: list[str]

    @property
    def ok(self) -> bool:
        return not self.mismatches


def read_episode(path: str | Path, hz: float = 50.0) -> RecordedEpisode:
    """The recorded episode of the bag at ``path``; BagError naming the bag if something is missing."""
    decode = MessageDecoder()
    bag = open_bag(path)
    custom = bag.custom_data
    if not custom.get("controller"):
        raise BagError(
            f"bag '{bag.path}': no controller in metadata.yaml custom_data (record with "
            "'ros2 bag record ... --custom-data controller=<t_graph|reference|hold>')"
        )
    events, q, base = [], {}, {}
    scans: list = []
    for msg in bag.messages({TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM}, scans):
        if msg.topic == TOPIC_EVENTS:
            events.append(decode("EpisodeEvent", msg.data))
        elif msg.topic == TOPIC_JOINT_STATES:
            js = decode("JointState", msg.data)
            q[stamp_step(js.header.stamp, hz)] = np.asarray(js.position, dtype=np.float64)
        else:
            od = decode("Odometry", msg.data)
            p = od.pose.pose.position
            base[stamp_step(od.header.stamp, hz)] = np.array([p.x, p.y, p.z])
    r, end = episode_span(events, bag.path)
    if not q:
        raise BagError(f"bag '{bag.path}': no {TOPIC_JOINT_STATES} messages")
    incomplete = ""
    if end is None:
        steps = recorded_steps(q)
        incomplete = incomplete_reason(steps, (f"{s.path.name}: {s.problem}" for s in scans if s.problem))
    return RecordedEpisode(
        controller=custom["controller"],
        checkpoint=custom.get("checkpoint", ""),
        reset_h=custom.get("reset_h", "false").lower() == "true",
        terrain=r.terrain,
        speed=float(r.speed),
        yaw_offset=float(r.yaw_offset),
        seed=int(r.seed),
        steps=int(end.step) if end is not None else steps,
        ending=int(end.kind) if end is not None else 0,
        reason=end.reason if end is not None else "",
        q=q,
        base_pos=base,
        incomplete=incomplete,
    )


def check_replay(path: str | Path) -> ReplayCheck:
    """Re-simulate the episode recorded in the bag at ``path`` and compare it exactly."""
    from fly_g1_policy.controllers import make_controller
    from fly_g1_sim.runner import run_episode
    from fly_g1_sim.terrain import make_terrain

    ep = read_episode(path)
    controller = make_controller(ep.controller, ep.checkpoint, reset_state_every_call=ep.reset_h)
    terrain = make_terrain(ep.terrain, ep.seed or None)
    record = run_episode(controller, terrain, ep.speed, ep.yaw_offset, max_calls=ep.steps)
    bad: list[str] = []
    if record.steps != ep.steps:
        bad.append(f"step count: bag {ep.steps}, replay {record.steps}")
    terminated = ep.ending == TERMINATION
    if ep.complete and terminated != record.metrics.terminated:  # an incomplete bag holds no ending
        bad.append(f"termination flag: bag {terminated}, replay {record.metrics.terminated}")
    elif ep.complete and terminated and ep.reason != record.metrics.termination_type:
        bad.append(f"termination type: bag '{ep.reason}', replay '{record.metrics.termination_type}'")
    n = min(record.steps, ep.steps)
    missing = [k for k in range(n + 1) if k not in ep.q]
    if missing:
        bad.append(f"bag lacks joint states of {len(missing)} steps (first {missing[:5]})")
    compared = 0
    for k in range(n + 1):
        if k in ep.q:
            compared += 1
            if not np.array_equal(ep.q[k], record.q[k]):
                diff = float(np.abs(ep.q[k] - record.q[k]).max())
                bad.append(f"joint positions differ from step {k} (max {diff:.3g} rad)")
                break
    if ep.base_pos:
        last = max(k for k in ep.base_pos if k <= n) if any(k <= n for k in ep.base_pos) else None
        if last is not None and not np.array_equal(ep.base_pos[last], record.base_pos[last]):
            bad.append(
                f"base position at step {last}: bag {ep.base_pos[last]}, replay {record.base_pos[last]}"
            )
    return ReplayCheck(ep, record.steps, compared, bad)
