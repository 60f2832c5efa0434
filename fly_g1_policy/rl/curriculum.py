"""Terrain curriculum: a difficulty level per terrain type, moved by the success rate at that level.

Each terrain type starts at ``start_level``; after ``window`` episodes at its level it moves up when the
success rate (the study's rule: no termination and world-x progress >= 0.7 v T) is >= ``promote``, down
when <= ``demote``. Types are sampled with weight ``weight_floor`` + failure rate at their current level,
so the terrains that fail get more episodes.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class Curriculum:
    """Levels and recent outcomes per terrain type; plain data, so it pickles into the training state."""

    def __init__(self, cfg: dict[str, Any]) -> None:
        self.terrains = list(cfg["terrains"])
        self.levels = [float(v) for v in cfg["levels"]]
        self.window = int(cfg["window"])
        self.promote = float(cfg["promote"])
        self.demote = float(cfg["demote"])
        self.floor = float(cfg["weight_floor"])
        self.level = {t: int(cfg["start_level"]) for t in self.terrains}
        self.recent: dict[str, list[bool]] = {t: [] for t in self.terrains}
        self.episodes = {t: 0 for t in self.terrains}

    def difficulty(self, terrain: str) -> float:
        return self.levels[self.level[terrain]]

    def weights(self) -> np.ndarray:
        """(n_terrains,) sampling probabilities."""
        fail = np.array([1.0 - np.mean(self.recent[t]) if self.recent[t] else 1.0 for t in self.terrains])
        w = self.floor + fail
        return w / w.sum()

    def report(self, terrain: str, level: int, success: bool) -> None:
        """One finished episode; outcomes from another level than the current one are ignored."""
        self.episodes[terrain] += 1
        if level != self.level[terrain]:
            return
        r = self.recent[terrain]
        r.append(bool(success))
        if len(r) >= self.window:
            rate = float(np.mean(r))
            if rate >= self.promote and self.level[terrain] < len(self.levels) - 1:
                self.level[terrain] += 1
                r.clear()
            elif rate <= self.demote and self.level[terrain] > 0:
                self.level[terrain] -= 1
                r.clear()
            else:
                del r[0]

    def state(self) -> dict[str, Any]:
        return {"level": dict(self.level), "recent": {k: list(v) for k, v in self.recent.items()},
                "episodes": dict(self.episodes)}  # fmt: skip

    def load(self, state: dict[str, Any]) -> None:
        self.level.update(state["level"])
        self.recent.update({k: list(v) for k, v in state["recent"].items()})
        self.episodes.update(state["episodes"])
