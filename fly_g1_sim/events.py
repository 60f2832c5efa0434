"""Episode event kinds: the one vocabulary of sim_node, intervention_node, the headless runner and the bags.

The values are ``fly_g1_msgs/msg/EpisodeEvent``'s constants (``kind`` on /fly_g1/events and in every bag),
so an :class:`EpisodeEvent` compares equal to the recorded ``uint8``.
"""

from __future__ import annotations

from enum import IntEnum


class EpisodeEvent(IntEnum):
    """What happened at a policy call (``EpisodeEvent.msg``'s ``kind``)."""

    RESET = 0
    """An episode starts; reason = its condition (terrain, speed, yaw offset, seed)."""
    TERMINATION = 1
    """A termination rule fired; reason = the termination type (domain | height | orientation)."""
    SUCCESS = 2
    """The episode ran its full length without termination and moved far enough."""
    INSUFFICIENT_PROGRESS = 3
    """The episode ran its length without termination but did not move far enough (the headless timeout)."""
    INTERVENTION_START = 4
    """An intervention acts from this call on; reason = its name."""
    INTERVENTION_END = 5
    """An intervention acted up to the call before this one; reason = its name."""

    @property
    def words(self) -> str:
        """Lower-case words for logs and reports, e.g. ``insufficient progress``."""
        return self.name.lower().replace("_", " ")

    @property
    def ends_episode(self) -> bool:
        """Whether the event is an episode's final one (termination, success, insufficient progress)."""
        return self in ENDINGS

    @classmethod
    def completion(cls, success: bool) -> EpisodeEvent:
        """The final event of an episode that ran its length without termination."""
        return cls.SUCCESS if success else cls.INSUFFICIENT_PROGRESS


ENDINGS: tuple[EpisodeEvent, ...] = (
    EpisodeEvent.TERMINATION,
    EpisodeEvent.SUCCESS,
    EpisodeEvent.INSUFFICIENT_PROGRESS,
)
"""The kinds that end an episode."""
