"""Loop timing statistics: achieved rate, period-error percentiles and missed deadlines."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass
class TimingStats:
    """Rolling statistics of a periodic loop with nominal ``period`` [s] over the last ``window`` ticks."""

    period: float
    window: int = 2500
    missed: int = 0
    ticks: int = 0

    def __post_init__(self) -> None:
        self._stamps: deque[float] = deque(maxlen=self.window + 1)

    def tick(self, now: float) -> None:
        """Record the wall time [s] at which one period started."""
        self._stamps.append(now)
        self.ticks += 1

    def miss(self) -> None:
        """Count one missed deadline."""
        self.missed += 1

    def summary(self) -> dict[str, float]:
        """rate [Hz], period error p50/p99/max [ms] (|actual - nominal| period), missed deadlines."""
        stamps = np.asarray(self._stamps)
        if stamps.size < 2:
            return {
                "rate_hz": 0.0,
                "p50_ms": float("nan"),
                "p99_ms": float("nan"),
                "max_ms": float("nan"),
                "missed": float(self.missed),
                "ticks": float(self.ticks),
            }
        periods = np.diff(stamps)
        err = np.abs(periods - self.period) * 1e3
        return {
            "rate_hz": float(1.0 / periods.mean()),
            "p50_ms": float(np.percentile(err, 50)),
            "p99_ms": float(np.percentile(err, 99)),
            "max_ms": float(err.max()),
            "missed": float(self.missed),
            "ticks": float(self.ticks),
        }

    def line(self) -> str:
        s = self.summary()
        return (
            f"rate {s['rate_hz']:.2f} Hz, period error p50 {s['p50_ms']:.3f} ms p99 {s['p99_ms']:.3f} ms "
            f"max {s['max_ms']:.3f} ms, missed deadlines {int(s['missed'])} of {int(s['ticks'])}"
        )
