"""The one episode of a bag: message stamp -> policy step, its RESET and final ``/fly_g1/events``, the
interventions it saw, and how far a bag that ends before its episode reaches.

A bag that holds the RESET but no final event (recorder killed, file cut short, recording stopped early)
is an *incomplete* episode: :func:`episode_span` returns ``end = None`` and the readers analyse the steps
the bag holds (:func:`recorded_steps`), saying why it is incomplete (:func:`incomplete_reason`).

Shared by the exact replay (:mod:`fly_g1_study.exact`) and the study's bag reader
(:mod:`fly_g1_study.bag_episode`). Event kinds: :class:`fly_g1_sim.events.EpisodeEvent`.
"""

from __future__ import annotations

from collections.abc import Container, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fly_g1_sim.bag import BagError
from fly_g1_sim.bridge import TOPIC_EVENTS, stamp_to_sec
from fly_g1_sim.events import ENDINGS as FINAL_KINDS
from fly_g1_sim.events import EpisodeEvent

RESET, TERMINATION = EpisodeEvent.RESET, EpisodeEvent.TERMINATION
INTERVENTION_START, INTERVENTION_END = EpisodeEvent.INTERVENTION_START, EpisodeEvent.INTERVENTION_END
MOTOR_STATE_RESET = "motor_state_reset"
ENDINGS: dict[EpisodeEvent, str] = {kind: kind.words for kind in FINAL_KINDS}
"""The kinds that end an episode and their words."""


def stamp_step(stamp: Any, hz: float) -> int:
    """The policy step of a message stamped at sim time ``stamp`` (builtin_interfaces/Time), at ``hz``."""
    return round(stamp_to_sec(stamp) * hz)


def episode_bounds(events: Iterable[Any], bag: str | Path) -> tuple[Any, Any]:
    """(the RESET event, the first final event) of a one-episode bag's events; BagError naming ``bag``
    when it does not hold exactly one RESET and at least one final event."""
    events = list(events)
    resets = [e for e in events if e.kind == RESET]
    ends = [e for e in events if e.kind in ENDINGS]
    if len(resets) != 1 or not ends:
        raise BagError(
            f"bag '{bag}': needs one RESET and one final event (termination/success/insufficient progress) "
            f"on {TOPIC_EVENTS}, found {len(resets)} RESET and {len(ends)} final events (one bag per episode)"
        )
    return resets[0], ends[0]


def episode_span(events: Iterable[Any], bag: str | Path) -> tuple[Any, Any | None]:
    """(the RESET event, the first final event or None when the bag ends before the episode does);
    BagError naming ``bag`` when it does not hold exactly one RESET."""
    events = list(events)
    resets = [e for e in events if e.kind == RESET]
    if len(resets) != 1:
        raise BagError(
            f"bag '{bag}': needs one RESET event on {TOPIC_EVENTS} (one bag per episode), found {len(resets)}"
        )
    ends = [e for e in events if e.kind in ENDINGS]
    return resets[0], (ends[0] if ends else None)


def contiguous(steps: Container[int]) -> int:
    """How many steps 0, 1, 2, ... ``steps`` holds without a gap."""
    n = 0
    while n in steps:
        n += 1
    return n


def recorded_steps(states: Container[int], *calls: Container[int]) -> int:
    """Policy calls of an incomplete episode that the bag holds in full: states 0..S (``states``) and every
    per-call record 0..S-1 (each of ``calls``); S is the largest such count."""
    s = contiguous(states) - 1
    for c in calls:
        s = min(s, contiguous(c))
    return max(s, 0)


def incomplete_reason(steps: int, problems: Iterable[str]) -> str:
    """The line that says why an episode is incomplete: it ends at ``steps`` without a final event, and
    what the bag's files report (truncation, torn chunk)."""
    text = f"no final event on {TOPIC_EVENTS}: the bag ends at step {steps}"
    problems = list(problems)
    return text + (f" ({'; '.join(problems)})" if problems else "")


@dataclass(frozen=True)
class InterventionPeriod:
    """An intervention in force on calls ``[start, end)`` (``end`` None: until the episode's end)."""

    name: str
    start: int
    end: int | None

    def __str__(self) -> str:
        return f"{self.name}@{self.start}-{'' if self.end is None else self.end}"


def intervention_periods(events: Iterable[Any], last_step: int | None = None) -> list[InterventionPeriod]:
    """The interventions of an episode from its INTERVENTION_START / _END events, in order of start;
    starts after ``last_step`` (the episode's end) are not part of it."""
    periods: list[InterventionPeriod] = []
    open_: dict[str, int] = {}
    marks = sorted(
        (int(e.step), e.kind == INTERVENTION_START, str(e.reason))
        for e in events
        if e.kind in (INTERVENTION_START, INTERVENTION_END)
    )
    for step, start, name in marks:
        if start:
            if (last_step is None or step <= last_step) and name not in open_:
                open_[name] = step
        elif name in open_:
            periods.append(InterventionPeriod(name, open_.pop(name), step))
    periods += [InterventionPeriod(name, step, None) for name, step in open_.items()]
    return sorted(periods, key=lambda p: (p.start, p.name))


def intervention_label(periods: list[InterventionPeriod], reset_h: bool, declared: str = "") -> str:
    """The study's intervention of an episode: ``reset`` (motor-state reset from call 0 to the end, or
    ``reset_h``), ``live_reset`` (switched on at a later call, or off before the end), ``substitution``;
    else ``declared`` (custom_data ``intervention``, when not none/intact), else ``intact``."""
    if reset_h:
        return "reset"
    if periods:
        first = periods[0]
        if first.name == MOTOR_STATE_RESET:
            return "reset" if first.start == 0 and first.end is None else "live_reset"
        return "substitution"
    if declared and declared.lower() not in ("none", "intact"):
        return declared
    return "intact"
