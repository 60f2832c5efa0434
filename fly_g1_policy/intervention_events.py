"""Exact start/end steps of interventions, independent of ROS.

policy_node feeds :class:`AppliedTracker` with what each call got and what the schedule holds next; the
tracker yields :class:`StateChange` records (published as ``fly_g1_msgs/msg/InterventionState``) such that
an intervention acted on exactly the calls ``[step it was added, step it was removed)``:

* an addition is reported at the first call that gets it (step and sim time of that call);
* a removal is reported as soon as it is known (after the N-th call of an N-call substitution, or at a
  clear / reset-off request), with step = last affected call + 1 and time = that call's time + one period.
  Nothing is reported for an intervention that was requested and withdrawn before any call got it.

intervention_node feeds :class:`InterventionEvents` with the RESET events and those states; it diffs
consecutive states (:func:`transitions`) into the INTERVENTION_END / _START events it publishes, each with
the condition of the latest RESET.
"""

from __future__ import annotations

from dataclasses import dataclass

from fly_g1_policy.intervention import Applied
from fly_g1_sim.events import EpisodeEvent


@dataclass(frozen=True)
class StateChange:
    """From policy call ``step`` (sim time ``time`` [s]) on, ``applied`` is in force."""

    step: int
    time: float
    applied: Applied


class AppliedTracker:
    """Turns per-call applied interventions and schedule changes into :class:`StateChange` records.

    Args:
        period: policy period [s] (1 / 50 Hz), for the time of a removal between calls.
    """

    def __init__(self, period: float) -> None:
        self.period = float(period)
        self.published = Applied()
        self.last_step: int | None = None
        self.last_time = 0.0

    def on_call(self, step: int, time: float, applied: Applied, upcoming: Applied) -> list[StateChange]:
        """After call ``step`` got ``applied``; ``upcoming`` is what the schedule gives the next call."""
        out = []
        if applied != self.published:
            self.published = applied
            out.append(StateChange(int(step), float(time), applied))
        self.last_step, self.last_time = int(step), float(time)
        return out + self.on_request(upcoming)

    def on_request(self, upcoming: Applied) -> list[StateChange]:
        """After a request changed the schedule: report the interventions that will no longer act."""
        kept = Applied(
            self.published.motor_state_reset and upcoming.motor_state_reset,
            self.published.substitution if self.published.substitution == upcoming.substitution else "",
        )
        if kept == self.published or self.last_step is None:
            return []
        self.published = kept
        return [StateChange(self.last_step + 1, self.last_time + self.period, kept)]


def transitions(before: Applied, after: Applied) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(ended, started) intervention names between two consecutive states."""
    old, new = before.names, after.names
    return tuple(n for n in old if n not in new), tuple(n for n in new if n not in old)


@dataclass(frozen=True)
class Condition:
    """An episode's condition as its RESET event carries it (terrain name, speed [m/s], yaw offset [rad],
    terrain seed); all empty before the first RESET."""

    terrain: str = ""
    speed: float = 0.0
    yaw_offset: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class InterventionEvent:
    """An INTERVENTION_START / _END event: intervention ``name`` at policy call ``step``, sim time
    ``time`` [s], in the episode of ``condition``."""

    kind: EpisodeEvent
    name: str
    step: int
    time: float
    condition: Condition


class InterventionEvents:
    """intervention_node's bookkeeping: the latest episode condition and the interventions in force."""

    def __init__(self) -> None:
        self.condition = Condition()
        self.state = Applied()

    def on_episode_event(self, kind: int, condition: Condition) -> None:
        """An event on /fly_g1/events; a RESET makes ``condition`` the current one."""
        if kind == EpisodeEvent.RESET:
            self.condition = condition

    def on_state(self, applied: Applied, step: int, time: float) -> list[InterventionEvent]:
        """policy_node's new state, in force from call ``step`` at ``time`` [s]: the ends, then the starts."""
        ended, started = transitions(self.state, applied)
        self.state = applied
        return [
            InterventionEvent(kind, name, int(step), float(time), self.condition)
            for kind, group in (
                (EpisodeEvent.INTERVENTION_END, ended),
                (EpisodeEvent.INTERVENTION_START, started),
            )
            for name in group
        ]
