"""The one episode of a bag: message stamp -> policy step, and its RESET and final ``/fly_g1/events``.

Shared by the exact replay (:mod:`fly_g1_sim.bag.exact`) and the study's bag reader
(:mod:`fly_g1_sim.study.bag_episode`). Event kinds are ``fly_g1_msgs/msg/EpisodeEvent``'s constants.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from fly_g1_sim.bag import BagError
from fly_g1_sim.bridge import TOPIC_EVENTS, stamp_to_sec

RESET, TERMINATION = 0, 1
"""EpisodeEvent.RESET (the episode's condition: terrain, speed, yaw offset, seed) and .TERMINATION."""
ENDINGS = {1: "termination", 2: "success", 3: "insufficient progress"}
"""EpisodeEvent kinds that end an episode (TERMINATION, SUCCESS, INSUFFICIENT_PROGRESS) and their words."""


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
