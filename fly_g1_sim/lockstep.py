"""sim_node's episode state machine without ROS: stepping, episode start and end, reset, pause and the
bookkeeping of ``~/step_simulation``, and what is published when.

:class:`LockstepCore` owns the :class:`~fly_g1_sim.runner.Simulator` and tells its :class:`Outputs` (the
node's publishers) when to send the observation, an episode event, the condition's command and the
terrain. Its caller serialises every call (sim_node holds one lock around each) and does the waiting:
the core never blocks and never reads a clock.

Rules:

* A reset spawns the robot on the condition, holds the spawn targets until a policy answers, and
  publishes, in this order, the command, the RESET event, observation 0 and the terrain. It cancels what a
  ``~/step_simulation`` call has left.
* One period (:meth:`LockstepCore.advance`) steps the physics with the current targets, publishes the
  observation, then applies the episode rules: the first termination is announced once (TERMINATION with
  its type) and ends the episode when ``end_on_termination``; at ``max_steps`` (0 = never) a running
  episode ends with SUCCESS or INSUFFICIENT_PROGRESS (:func:`fly_g1_sim.episode.is_success`). Once over,
  a period only publishes the final observation again.
* Targets answer the observation they carry (step, stamp); in lockstep mode an answer to another
  observation is stale and dropped; after the episode's end targets are ignored.
* Lockstep: the first accepted targets of an episode fix its source (the publishing policy's tag,
  JointTargets ``header.frame_id``); targets of another source are counted and rejected
  (:attr:`TargetsVerdict.FOREIGN`: a second policy on the graph) until the next reset.
* Un-pausing at step 0 publishes observation 0 again (late subscribers get the episode from step 0).
* With ``hold_for_policy`` an episode is *held* at step 0 after each reset (the robot on its hoist: no
  physics step, no sim time) until targets answering observation 0 are accepted
  (:attr:`TargetsVerdict.STARTED`); only then does the free-running loop advance it. A ``~/step_simulation``
  request advances a held episode too (an explicit step starts it). The caller re-sends observation 0 and
  warns while an episode is held (:meth:`LockstepCore.held`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Protocol as TypingProtocol

import numpy as np

from fly_g1_sim.bridge import stamp_parts
from fly_g1_sim.episode import Protocol, is_success
from fly_g1_sim.events import EpisodeEvent
from fly_g1_sim.input_ranges import InputRanges, MessageError, check
from fly_g1_sim.interface import targets_from_action15
from fly_g1_sim.perturbation import Perturbation
from fly_g1_sim.runner import Simulator
from fly_g1_sim.terrain import TerrainInstance, make_terrain, terrain_names

Stamp = tuple[int, int]
"""(sec, nanosec) of a message stamp."""


class Outputs(TypingProtocol):
    """What the core publishes; sim_node's publishers implement it."""

    def observation(self) -> None:
        """The simulator's current state (joint states, IMU, clock, odometry, TF)."""

    def event(self, kind: EpisodeEvent, reason: str) -> None:
        """An episode event at the current step and sim time, with the episode's condition."""

    def command(self, speed: float) -> None:
        """The condition's command (forward speed [m/s]), latched."""

    def terrain(self) -> None:
        """The current terrain (markers, viewer)."""


class TargetsVerdict(Enum):
    """What :meth:`LockstepCore.on_targets` did with joint targets."""

    ACCEPTED = "accepted"
    RESUMED = "resumed"
    """Accepted, and the first targets after a realtime policy loss was reported."""
    STALE = "stale"
    """Lockstep: an answer to an earlier observation (e.g. a re-sent step 0); dropped."""
    OVER = "over"
    """The episode has ended; ignored."""
    FOREIGN = "foreign"
    """Lockstep: from another source than the episode's first targets (a second policy); rejected."""
    STARTED = "started"
    """Accepted: the first answer to observation 0 of an episode held for its policy, which starts now."""


@dataclass(frozen=True)
class StepRequest:
    """One ``~/step_simulation`` call: ``steps`` periods from period count ``start``, under ``serial``."""

    start: int
    serial: int
    steps: int


def episode_terrain(name: str, seed: int) -> TerrainInstance:
    """Terrain instance ``name`` (seed 0 = the evaluation instance); ValueError naming the known ones."""
    if name not in terrain_names():
        raise ValueError(f"unknown terrain '{name}' (known: {', '.join(terrain_names())})")
    return make_terrain(name, seed or None)


def reset_problems(terrain: str, speed: float, yaw_offset: float, ranges: InputRanges) -> list[str]:
    """Why a reset request (terrain name, speed [m/s], yaw offset [rad]) is refused; empty when valid."""
    problems = []
    if terrain not in terrain_names():
        problems.append(f"unknown terrain '{terrain}' (known: {', '.join(terrain_names())})")
    for name, value, rng in (
        ("speed", speed, ranges.reset_speed),
        ("yaw_offset", yaw_offset, ranges.reset_yaw_offset),
    ):
        try:
            check(name, value, rng)
        except MessageError as exc:
            problems.append(str(exc))
    return problems


class LockstepCore:
    """The episode of sim_node: condition, step count, targets, pause and step requests.

    Args:
        sim: the simulator (its terrain is replaced at each :meth:`reset`).
        protocol: the study's termination and success constants.
        out: where observations, events, the command and the terrain go.
        lockstep: whether targets must answer the current observation (mode lockstep) or any (realtime).
        max_steps: policy periods per episode (0 = unlimited).
        end_on_termination: whether a termination ends the episode (else it is announced and the sim runs on).
        paused: start paused.
        perturbation: what every episode is perturbed by (:mod:`fly_g1_sim.perturbation`; None: nothing).
        hold_for_policy: hold each episode at step 0 until a policy answers observation 0 (module rules).
    """

    def __init__(
        self,
        sim: Simulator,
        protocol: Protocol,
        out: Outputs,
        *,
        lockstep: bool,
        max_steps: int,
        end_on_termination: bool,
        paused: bool,
        perturbation: Perturbation | None = None,
        hold_for_policy: bool = False,
    ) -> None:
        self.sim, self.protocol, self.out = sim, protocol, out
        self.perturbation = perturbation or Perturbation()
        self.lockstep, self.max_steps, self.end_on_termination = lockstep, max_steps, end_on_termination
        self.paused = paused
        self.hold_for_policy = hold_for_policy
        self.started = not hold_for_policy
        """Whether the episode may advance freely (always, without ``hold_for_policy``)."""
        self.pending_steps = 0
        self.step_serial = 0
        """Bumped by each step request, pause change and reset (cancels the step request in progress)."""
        self.periods = 0
        """Policy periods advanced since start (never reset; step requests count them)."""
        self.last_targets_at = 0
        """``periods`` when targets were last accepted."""
        self.policy_lost = False
        self.stale = 0
        self.end_text = ""
        """Why the episode ended (empty while it runs)."""
        self.speed, self.yaw_offset, self.seed = 0.0, 0.0, 0
        self.step = 0
        self.done = False
        self.terminated = False
        self.start_x = 0.0
        self.targets = targets_from_action15(np.zeros(15))
        self.answer: tuple[int, Stamp] | None = None
        self.obs_stamp: Stamp = (0, 0)
        self.source: str | None = None
        """The episode's targets source (lockstep; None until its first accepted targets)."""
        self.foreign = 0
        """Targets rejected as from another source (all episodes)."""

    # ------------------------------------------------------------------ episode
    def reset(self, terrain: TerrainInstance, speed: float, yaw: float, seed: int) -> None:
        """Start an episode on ``terrain`` at command ``speed`` [m/s], yaw offset ``yaw`` [rad], seed
        ``seed`` (terrain instance and observation noise), under the core's perturbation."""
        self.sim.reset(terrain, speed=speed, yaw=yaw, seed=seed, perturbation=self.perturbation)
        self.sim.set_gains()
        self.speed, self.yaw_offset, self.seed = speed, yaw, seed
        self.step = 0
        self.done = False
        self.started = not self.hold_for_policy
        self.end_text = ""
        self.pending_steps = 0
        self.step_serial += 1
        self.last_targets_at = self.periods
        self.policy_lost = False
        self.terminated = False
        self.start_x = float(self.sim.base_pos()[0])
        self.targets = targets_from_action15(np.zeros(15))  # spawn targets until a policy answers
        self.answer = None
        self.source = None
        self.out.command(speed)
        reason = f"terrain={self.sim.terrain.name} speed={speed} yaw_offset={yaw} seed={seed}"
        if not self.perturbation.is_none:
            reason += f" perturbation: {self.perturbation.describe()}"
        self.out.event(EpisodeEvent.RESET, reason)
        self.publish_observation()
        self.out.terrain()

    def publish_observation(self) -> None:
        """Send the current state; targets must answer its (step, stamp) from now on."""
        self.obs_stamp = stamp_parts(self.sim.time)
        self.out.observation()

    def advance(self) -> str | None:
        """One policy period (see the module rules); the ending ('completed' or the termination type) when
        the episode ended at this period, else None."""
        if self.done:
            self.publish_observation()  # hold the final state, keep the topics alive
            return None
        self.sim.step(self.targets)
        self.started = True
        self.step += 1
        self.periods += 1
        if self.pending_steps > 0:
            self.pending_steps -= 1
        self.publish_observation()
        term = None if self.terminated else self.sim.termination(self.protocol)
        if term is not None:
            self.terminated = True  # announced once; with end_on_termination false the sim runs on
            self.out.event(EpisodeEvent.TERMINATION, term)
            self.done = self.end_on_termination
        if not self.done and self.max_steps and self.step >= self.max_steps:
            dx = float(self.sim.base_pos()[0]) - self.start_x
            need = self.protocol.required_displacement(self.speed)
            success = is_success(self.terminated, self.step, self.protocol.policy_calls, dx, need)
            self.out.event(
                EpisodeEvent.completion(success), f"dx={dx:.3f} m required={need:.3f} m steps={self.step}"
            )
            self.done = True
        if not self.done:
            return None
        ending = term or "completed"
        self.end_text = f"ended at step {self.step}: {ending}"
        return ending

    # ------------------------------------------------------------------ targets
    def answered(self) -> bool:
        """Whether targets answering the current observation have been accepted."""
        return self.answer == (self.step, self.obs_stamp)

    def on_targets(
        self,
        step: int,
        stamp: Stamp,
        q: np.ndarray,
        kp: np.ndarray | None,
        kd: np.ndarray | None,
        source: str = "",
    ) -> TargetsVerdict:
        """Valid targets (29 positions [rad], optional gains) answering observation (``step``, ``stamp``),
        from ``source`` (the publisher's tag)."""
        if self.done:
            return TargetsVerdict.OVER
        if self.lockstep and self.source is not None and source != self.source:
            self.foreign += 1
            return TargetsVerdict.FOREIGN
        answer = (int(step), stamp)
        if self.lockstep and answer != (self.step, self.obs_stamp):
            self.stale += 1
            return TargetsVerdict.STALE
        self.targets = q
        if kp is not None or kd is not None:
            self.sim.set_gains(kp, kd)
        self.answer = answer
        self.last_targets_at = self.periods
        if self.lockstep and self.source is None:
            self.source = source
        if not self.started and answer == (0, self.obs_stamp) and self.step == 0:
            self.started = True
            return TargetsVerdict.STARTED
        if self.policy_lost:
            self.policy_lost = False
            return TargetsVerdict.RESUMED
        return TargetsVerdict.ACCEPTED

    def lost_policy(self, periods: int) -> int | None:
        """Realtime: the periods without accepted targets once they reach ``periods`` (> 0), reported once
        per loss; None otherwise."""
        since = self.periods - self.last_targets_at
        if periods <= 0 or self.done or self.policy_lost or since < periods:
            return None
        self.policy_lost = True
        return since

    # ------------------------------------------------------------------ pause and step requests
    def set_pause(self, paused: bool) -> None:
        """Pause or run; cancels what a step request has left. Un-pausing at step 0 re-sends observation 0."""
        was_paused = self.paused
        self.paused = bool(paused)
        self.pending_steps = 0
        self.step_serial += 1
        if was_paused and not self.paused and self.step == 0 and not self.done:
            self.publish_observation()

    def running(self) -> bool:
        """Whether the loop advances now (not paused and not held, or with requested steps left)."""
        return (not self.paused and self.started) or self.pending_steps > 0

    def held(self) -> bool:
        """Whether the episode is held at step 0 for its policy's first answer (not paused, not over)."""
        return not self.started and not self.paused and not self.done and self.pending_steps == 0

    def step_refusal(self) -> str | None:
        """Why a step request is refused now (not paused, episode over); None when it may run."""
        if not self.paused:
            return "not paused: call ~/set_pause {data: true} first"
        if self.done:
            return f"episode is over ({self.end_text}): call ~/reset first"
        return None

    def begin_steps(self, steps: int) -> StepRequest:
        """Request ``steps`` (> 0) periods while paused; a newer request, pause change or reset cancels it."""
        self.step_serial += 1
        self.pending_steps = steps
        return StepRequest(self.periods, self.step_serial, steps)

    def steps_settled(self, request: StepRequest) -> bool:
        """Whether ``request`` has nothing left to wait for (done, cancelled, or the episode ended)."""
        return self.pending_steps == 0 or self.step_serial != request.serial or self.done

    def finish_steps(self, request: StepRequest) -> tuple[bool, str]:
        """(all steps done, the reply text) of ``request``; cancels what it has left."""
        done = self.periods - request.start
        if self.step_serial == request.serial and self.pending_steps:
            self.pending_steps = 0  # never leave steps running after the answer
        success = done == request.steps
        why = ""
        if not success:
            why = f" ({self.end_text})" if self.done else " (cancelled by ~/set_pause or ~/reset)"
        return success, f"advanced {done} of {request.steps} steps, at step {self.step}{why}"
