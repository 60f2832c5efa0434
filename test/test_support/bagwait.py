"""Wait on what a bag being recorded holds (its flushed chunks), instead of sleeping a fixed time."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path


def bag_counts(bag: Path) -> dict[str, int]:
    """Messages per topic in the chunks of ``bag`` written so far ({} while it cannot be read yet)."""
    from fly_g1_sim.bag import BagError
    from fly_g1_sim.bag.reader import open_bag

    try:
        counts: dict[str, int] = {}
        for scan in open_bag(bag).scan():
            for topic, n in scan.counts.items():
                counts[topic] = counts.get(topic, 0) + n
        return counts
    except (BagError, OSError):
        return {}


def wait_for_bag(bag: Path, done: Callable[[dict[str, int]], bool], timeout: float) -> dict[str, int]:
    """Poll ``bag_counts(bag)`` every 0.2 s until ``done(counts)`` or ``timeout`` [s]; the last counts."""
    end = time.monotonic() + timeout
    counts = bag_counts(bag)
    while not done(counts) and time.monotonic() < end:
        time.sleep(0.2)
        counts = bag_counts(bag)
    return counts
