"""Exact start/end steps of interventions, independent of ROS.

policy_node feeds :class:`AppliedTracker` with what each call got and what the schedule holds next; the
tracker yields :class:`StateChange` records (published as ``fly_g1_msgs/msg/InterventionState``) such that
an intervention acted on exactly the calls ``[step it was added, step it was removed)``:

* an addition is reported at the first call that gets it (step and sim time of that call);
* a removal is reported as soon as it is known (after the N-th call of an N-call substitution, or at a
  clear / reset-off request), with step = last affected call + 1 and time = that call's time + one period.
  Nothing is reported for an intervention that was requested and withdrawn before any call got it.

intervention_node diffs consecutive states with :func:`transitions` to publish START / END events.
"""

from __future__ import annotations

from dataclasses import dataclass

from fly_g1_policy.intervention import Applied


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
