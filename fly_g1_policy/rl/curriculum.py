"""Terrain curricula: a difficulty level per terrain type moved by the success rate at that level
(:class:`Curriculum`), or a level per environment moved by the distance walked (:class:`EnvLevels`).

Each terrain type starts at ``start_level``; after ``window`` episodes at its level it moves up when the
success rate (the study's rule: no termination and world-x progress >= 0.7 v T) is >= ``promote``, down
when <= ``demote``. Types are sampled with weight ``weight_floor`` + failure rate at their current level,
so the terrains that fail get more episodes, unless ``weights`` fixes the sampling weight of each type.
``fixed_levels`` ({terrain type: level index}) holds the named types at that level in both curricula, from
the start and over a loaded state; their outcomes still count in the success statistics.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fly_g1_policy.schemas import RLCurriculum


def held_levels(cfg: RLCurriculum) -> dict[str, int]:
    """``cfg.fixed_levels`` checked: {terrain type of ``cfg.terrains``: index into ``cfg.levels``} (empty
    without the key)."""
    held = {str(t): int(k) for t, k in (cfg.fixed_levels or {}).items()}
    unknown = sorted(set(held) - set(cfg.terrains))
    if unknown:
        raise ValueError(f"rl.yaml curriculum.fixed_levels: unknown terrain types {unknown}")
    bad = {t: k for t, k in held.items() if not 0 <= k < len(cfg.levels)}
    if bad:
        raise ValueError(f"rl.yaml curriculum.fixed_levels: level indices {bad} outside the levels")
    return held


class Curriculum:
    """Levels and recent outcomes per terrain type; plain data, so it pickles into the training state."""

    def __init__(self, cfg: RLCurriculum) -> None:
        self.terrains = list(cfg.terrains)
        self.levels = [float(v) for v in cfg.levels]
        self.window = int(cfg.window)
        self.promote = float(cfg.promote)
        self.demote = float(cfg.demote)
        self.floor = float(cfg.weight_floor)
        self.held = held_levels(cfg)
        """{terrain type: level index} held fixed (``fixed_levels``)."""
        self.level = {t: self.held.get(t, int(cfg.start_level)) for t in self.terrains}
        self.recent: dict[str, list[bool]] = {t: [] for t in self.terrains}
        self.episodes = {t: 0 for t in self.terrains}
        self.fixed: np.ndarray | None = None
        """Sampling probabilities from ``weights`` (a weight per terrain type), or None."""
        if cfg.weights is not None:
            w = cfg.weights
            if set(w) != set(self.terrains):
                raise ValueError(
                    f"rl.yaml curriculum.weights must name exactly {self.terrains}, got {sorted(w)}"
                )
            fixed = np.array([float(w[t]) for t in self.terrains])
            if not (np.all(fixed >= 0) and fixed.sum() > 0):
                raise ValueError(f"rl.yaml curriculum.weights must be >= 0 with a positive sum, got {w}")
            self.fixed = fixed / fixed.sum()

    def difficulty(self, terrain: str) -> float:
        return self.levels[self.level[terrain]]

    def weights(self) -> np.ndarray:
        """(n_terrains,) sampling probabilities."""
        if self.fixed is not None:
            return self.fixed
        fail = np.array([1.0 - np.mean(self.recent[t]) if self.recent[t] else 1.0 for t in self.terrains])
        w = self.floor + fail
        return w / w.sum()

    def report(self, terrain: str, level: int, success: bool) -> None:
        """One finished episode; outcomes from another level than the current one are ignored, and a held
        type's level does not move."""
        if terrain in self.held:
            if level == self.level[terrain]:
                self.record(terrain, success)
            return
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

    def record(self, terrain: str, success: bool) -> None:
        """One finished episode's outcome for the success statistics only (levels set elsewhere)."""
        self.episodes[terrain] += 1
        r = self.recent[terrain]
        r.append(bool(success))
        del r[: max(0, len(r) - self.window)]

    def state(self) -> dict[str, Any]:
        return {"level": dict(self.level), "recent": {k: list(v) for k, v in self.recent.items()},
                "episodes": dict(self.episodes)}  # fmt: skip

    def load(self, state: dict[str, Any]) -> None:
        self.level.update(state["level"])
        self.recent.update({k: list(v) for k, v in state["recent"].items()})
        self.episodes.update(state["episodes"])
        for t, k in self.held.items():  # a held type's loaded outcomes from another level do not count
            if self.level[t] != k:
                self.level[t], self.recent[t] = k, []


class EnvLevels:
    """The distance curriculum: a level per (worker, env, terrain type), moved by how far each episode got.

    After an episode on terrain ``t`` at the env's current level there: one level up when its world-x
    progress reached ``min(promote_distance, success_factor * v * T)`` (a set distance, or what the study
    asks of a slow command); one level down when it fell short of ``demote_fraction * v * T`` (v: the
    commanded speed, T: the full episode duration). An env that passes the top level goes to a level drawn
    uniformly from all levels, so the top level never empties the lower ones. Each env starts at a level
    drawn uniformly from ``[0, start[t]]``. Outcomes at a level the env has left since are ignored.
    """

    def __init__(
        self,
        cfg: RLCurriculum,
        shape: tuple[int, int],
        start: dict[str, int],
        success_factor: float,
        duration_s: float,
        seed: int,
    ) -> None:
        """``cfg``: rl.yaml ``curriculum`` (``terrains``, ``levels``, ``distance``); ``shape``: (workers,
        envs per worker); ``start``: level index per terrain type to draw the first levels below."""
        d = cfg.distance
        if d is None:
            raise ValueError("rl.yaml curriculum.mode distance needs curriculum.distance")
        self.terrains = list(cfg.terrains)
        self.n_levels = len(cfg.levels)
        self.promote_distance = float(d.promote_distance)
        self.demote_fraction = float(d.demote_fraction)
        self.success_factor = float(success_factor)
        self.duration_s = float(duration_s)
        self.rng = np.random.default_rng([int(seed), 20_000])
        hi = np.array([min(int(start.get(t, 0)), self.n_levels - 1) for t in self.terrains])
        self.table = self.rng.integers(0, hi + 1, size=(*shape, len(self.terrains)))
        """(workers, envs, terrains) level indices."""
        self.held = {self.terrains.index(t): k for t, k in held_levels(cfg).items()}
        """{terrain column: level index} held fixed (``fixed_levels``)."""
        self._hold()

    def _hold(self) -> None:
        """Put every env's held terrain columns at their fixed level."""
        for k, level in self.held.items():
            self.table[:, :, k] = level

    def levels_of(self, worker: int, env: int) -> dict[str, int]:
        """The env's level index per terrain type."""
        return {t: int(v) for t, v in zip(self.terrains, self.table[worker, env], strict=True)}

    def report(self, worker: int, env: int, terrain: str, level: int, progress_m: float, speed: float) -> int:
        """One finished episode of env ``(worker, env)``; returns the move (-1, 0, +1, or the jump)."""
        k = self.terrains.index(terrain)
        now = int(self.table[worker, env, k])
        if level != now or k in self.held:
            return 0
        commanded = speed * self.duration_s
        if progress_m >= min(self.promote_distance, self.success_factor * commanded):
            new = now + 1 if now + 1 < self.n_levels else int(self.rng.integers(0, self.n_levels))
        elif progress_m < self.demote_fraction * commanded:
            new = max(now - 1, 0)
        else:
            new = now
        self.table[worker, env, k] = new
        return new - now

    def typical(self) -> dict[str, int]:
        """Median level per terrain type over all envs (rounded down): the run's level for logs."""
        return {t: int(np.floor(np.median(self.table[:, :, k]))) for k, t in enumerate(self.terrains)}

    def mean(self) -> dict[str, float]:
        """Mean level index per terrain type over all envs."""
        return {t: float(self.table[:, :, k].mean()) for k, t in enumerate(self.terrains)}

    def state(self) -> dict[str, Any]:
        return {"table": self.table.tolist(), "rng": self.rng.bit_generator.state}

    def load(self, state: dict[str, Any]) -> None:
        table = np.asarray(state["table"], dtype=self.table.dtype)
        if table.shape != self.table.shape:
            raise ValueError(f"distance curriculum table {table.shape} does not fit {self.table.shape}")
        self.table = table
        self.rng.bit_generator.state = state["rng"]
        self._hold()
