"""Training configuration: ``config/train.yaml`` (or a path), with the connectome overrides resolved."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

from fly_g1_sim.config import ConfigError, load_config, merge_config, resolve_base

REQUIRED = ("seed", "teacher", "iterations", "workers", "rollout", "mixing", "learner", "eval")


def load_train_config(name_or_path: str = "train") -> dict[str, Any]:
    """Load a training config by name (``config/<name>.yaml``) or by file path; ConfigError if incomplete."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        with path.open() as f:
            cfg = yaml.safe_load(f)
        if not isinstance(cfg, dict):
            raise ConfigError(f"training config {path} must hold a mapping")
        cfg = resolve_base(cfg, str(path))
    elif path.suffix in (".yaml", ".yml"):
        raise ConfigError(f"training config not found: {path}")
    else:
        cfg = load_config(name_or_path)
    missing = [k for k in REQUIRED if k not in cfg]
    if missing:
        raise ConfigError(f"training config '{name_or_path}' lacks: {', '.join(missing)}")
    mix = cfg["mixing"]
    if not (0.0 <= float(mix["beta_end"]) <= float(mix["beta_start"]) <= 1.0):
        raise ConfigError("mixing needs 0 <= beta_end <= beta_start <= 1")
    if int(cfg["learner"]["bptt"]) < 1 or int(cfg["rollout"]["episodes"]) < 1:
        raise ConfigError("learner.bptt and rollout.episodes must be >= 1")
    return cfg


def connectome_config(cfg: dict[str, Any]) -> dict[str, Any]:
    """``config/connectome.yaml`` with the training config's ``connectome`` overrides merged in."""
    return merge_config(load_config("connectome"), cfg.get("connectome") or {})


def config_digest(cfg: dict[str, Any]) -> str:
    """sha256 of the config's canonical JSON (a resumed run must have the same one)."""
    return hashlib.sha256(json.dumps(cfg, sort_keys=True).encode()).hexdigest()


def beta_at(cfg: dict[str, Any], iteration: int) -> float:
    """Teacher share of the executed action at ``iteration`` (linear decay, then constant)."""
    mix = cfg["mixing"]
    b0, b1, n = float(mix["beta_start"]), float(mix["beta_end"]), max(1, int(mix["decay_iterations"]))
    return b1 if iteration >= n else b0 + (b1 - b0) * iteration / n


def core_connectome(cfg: dict[str, Any]) -> Any:
    """The training core's support: the connectome of :func:`connectome_config`, or its resource-matched
    control when the config names one (``control: {name, seed, options}``, :mod:`fly_g1_policy.controls`)."""
    from fly_g1_policy.connectome import build_connectome
    from fly_g1_policy.controls import make_control

    con = build_connectome(connectome_config(cfg))
    ctl = cfg.get("control")
    if not ctl:
        return con
    unknown = sorted(set(ctl) - {"name", "seed", "options"})
    if unknown or "name" not in ctl:
        raise ConfigError(f"training config 'control' needs name (and seed, options), got {sorted(ctl)}")
    return make_control(con, str(ctl["name"]), int(ctl.get("seed", 0)), **(ctl.get("options") or {}))
