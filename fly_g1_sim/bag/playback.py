"""When to publish each recorded message during ``ros2 bag play`` (pure timing, no DDS).

A message logged ``dt`` after the bag's first message is due ``dt / rate`` seconds of wall time after
playback starts; ``rate = 0`` means as fast as possible (due immediately, order kept). ``Clock`` times
for a bag without a recorded ``/clock`` are the log times themselves (rosbag2's ``--clock``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.reader import RawMessage


def check_rate(rate: float) -> float:
    if not rate >= 0.0:  # also catches NaN
        raise BagError(f"playback rate must be >= 0 (0 = as fast as possible), got {rate}")
    return float(rate)


def due_times(messages: Iterable[RawMessage], rate: float) -> Iterator[tuple[float, RawMessage]]:
    """(seconds after start when due, message) for messages in log-time order."""
    rate = check_rate(rate)
    t0: int | None = None
    for msg in messages:
        if t0 is None:
            t0 = msg.log_time_ns
        yield ((msg.log_time_ns - t0) / 1e9 / rate if rate > 0 else 0.0), msg


def sorted_by_log_time(messages: Iterable[RawMessage], window: int = 1000) -> Iterator[RawMessage]:
    """Messages re-ordered by log time within a sliding window (files hold them in receive order,
    which is log-time order up to writer-thread interleaving), bounded memory."""
    import heapq

    heap: list[tuple[int, int, RawMessage]] = []
    for i, msg in enumerate(messages):
        heapq.heappush(heap, (msg.log_time_ns, i, msg))
        if len(heap) > window:
            yield heapq.heappop(heap)[2]
    while heap:
        yield heapq.heappop(heap)[2]
