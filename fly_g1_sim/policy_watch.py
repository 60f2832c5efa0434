"""When sim_node says that no policy is answering (no ROS, no clock of its own: the caller passes the time).

Two cases, each warned at once when it is due and then every ``warn_period`` seconds while it lasts:

* an episode held at step 0 for its policy's first answer (:meth:`PolicyWatch.held`): the first warning
  ``warn_period`` seconds after the hold began;
* lockstep deadlines passing without an answer (:meth:`PolicyWatch.deadline`): the first warning at the
  ``missed_in_row``-th missed deadline in a row (0 = never); an answered deadline ends the run.
"""

from __future__ import annotations


class PolicyWatch:
    """Warning schedule of sim_node's "no policy" messages.

    Args:
        warn_period: seconds between repeated warnings (> 0).
        missed_in_row: lockstep: missed deadlines in a row before the first warning (0 = never).
    """

    def __init__(self, warn_period: float, missed_in_row: int) -> None:
        if not warn_period > 0:
            raise ValueError(f"warn_period must be > 0 s, got {warn_period}")
        self.warn_period, self.missed_in_row = float(warn_period), int(missed_in_row)
        self._held_since: float | None = None
        self._held_warned: float | None = None
        self.missed = 0
        """Missed deadlines in the current run (0 after an answered one)."""
        self._missed_warned: float | None = None

    def held(self, now: float) -> float | None:
        """The episode is held at time ``now`` [s]: the seconds it has been held when a warning is due."""
        if self._held_since is None:
            self._held_since = now
        last = self._held_warned if self._held_warned is not None else self._held_since
        if now - last < self.warn_period:
            return None
        self._held_warned = now
        return now - self._held_since

    def released(self) -> None:
        """The hold ended (a policy answered, or the episode was stepped)."""
        self._held_since = self._held_warned = None

    def deadline(self, answered: bool, now: float) -> int | None:
        """A lockstep deadline at ``now`` [s], ``answered`` or missed: the missed deadlines in a row when a
        warning is due."""
        if answered:
            self.missed, self._missed_warned = 0, None
            return None
        self.missed += 1
        if self.missed_in_row <= 0 or self.missed < self.missed_in_row:
            return None
        if self._missed_warned is not None and now - self._missed_warned < self.warn_period:
            return None
        self._missed_warned = now
        return self.missed
