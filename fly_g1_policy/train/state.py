"""Resumable training state: ``<run>/state.pt`` (weights, optimiser, buffer, counters, logs), atomic.

Every random choice of iteration i is drawn from ``np.random.default_rng([seed, i, purpose])``, so a run
stopped after iteration k and resumed repeats exactly what the uninterrupted run would have done.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch


@dataclass
class TrainState:
    """Everything a resumed run needs besides the config."""

    iteration: int = 0
    buffer: list[dict[str, Any]] = field(default_factory=list)
    """Episodes: {"p": (T, 82) float32, "labels": (T, 15) float32, "iteration": int}."""
    log: list[dict[str, Any]] = field(default_factory=list)
    evals: list[dict[str, Any]] = field(default_factory=list)
    best: dict[str, Any] | None = None
    """{"iteration", "score", "summary", "model": state_dict} of the best evaluation so far."""
    samples_collected: int = 0
    samples_trained: int = 0
    gradient_steps: int = 0
    wall_rollout_s: float = 0.0
    wall_learn_s: float = 0.0
    wall_eval_s: float = 0.0
    wall_total_s: float = 0.0
    config_digest: str = ""


def save_state(
    path: Path, state: TrainState, model: torch.nn.Module, optimizer: torch.optim.Optimizer
) -> None:
    """Write ``state`` plus model and optimiser state to ``path`` (temp file + rename: never half-written)."""
    blob = {
        "state": state.__dict__,
        "model": model.state_dict(),
        "optimizer": optimizer.state_dict(),
        "torch_version": torch.__version__,
    }
    tmp = path.with_suffix(".tmp")
    torch.save(blob, tmp)
    os.replace(tmp, path)


def load_state(path: Path, model: torch.nn.Module, optimizer: torch.optim.Optimizer) -> TrainState:
    """Restore model and optimiser in place from ``path`` and return the :class:`TrainState`."""
    blob = torch.load(path, map_location="cpu", weights_only=False)
    model.load_state_dict(blob["model"])
    optimizer.load_state_dict(blob["optimizer"])
    state = TrainState()
    for key, value in blob["state"].items():
        setattr(state, key, value)
    return state


def iteration_rng(seed: int, iteration: int, purpose: int) -> np.random.Generator:
    """The generator for one purpose (0 conditions, 1 batches) of one iteration."""
    return np.random.default_rng([int(seed), int(iteration), int(purpose)])
