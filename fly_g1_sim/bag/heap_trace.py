"""The recorder's optional Python heap trace (tracemalloc), for debugging its memory.

With the environment variable ``FLY_G1_RECORDER_TRACEMALLOC`` set to a number of frames (e.g. 1), the
Python heap is traced and every stats line adds its traced size and the allocation sites that grew most
since the first stats line (Python allocations only, not DDS or allocator overhead).
"""

from __future__ import annotations

import os
import tracemalloc

TRACEMALLOC_ENV = "FLY_G1_RECORDER_TRACEMALLOC"
HEAP_TOP = 3
"""Allocation sites listed per stats line when the heap is traced."""


class HeapTrace:
    """Python heap growth since the first report (tracemalloc), for the stats line; inactive if frames <= 0.

    Args:
        frames: traceback depth per allocation (0 = do not trace).
    """

    def __init__(self, frames: int) -> None:
        self.active = frames > 0
        self._base: tracemalloc.Snapshot | None = None
        if self.active and not tracemalloc.is_tracing():
            tracemalloc.start(frames)

    def report(self) -> str:
        """``python heap X MiB traced, grown: site +KiB, ...`` ('' when inactive)."""
        if not self.active:
            return ""
        snap = tracemalloc.take_snapshot().filter_traces([tracemalloc.Filter(False, tracemalloc.__file__)])
        self._base = self._base or snap
        top = snap.compare_to(self._base, "lineno")[:HEAP_TOP]
        sites = ", ".join(
            f"{os.path.basename(frame.filename)}:{frame.lineno} {st.size_diff / 1024:+.0f} KiB"
            for st in top
            for frame in [st.traceback[0]]
        )
        return f"; python heap {tracemalloc.get_traced_memory()[0] / 2**20:.2f} MiB traced, grown: {sites}"


def heap_trace_from_env() -> HeapTrace:
    """The trace that ``FLY_G1_RECORDER_TRACEMALLOC`` asks for (inactive when unset or 0)."""
    return HeapTrace(int(os.environ.get(TRACEMALLOC_ENV, "0") or 0))
