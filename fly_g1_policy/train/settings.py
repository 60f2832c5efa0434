"""Training configuration helpers: the connectome a stage trains on, the config digest and the mixing
schedule (``config/train*.yaml``, loaded by :func:`fly_g1_sim.typed_config.load` as a TrainConfig)."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from fly_g1_policy.schemas import ConnectomeConfig, TrainConfig
from fly_g1_sim.config import load_config, merge_config
from fly_g1_sim.typed_config import build


def connectome_config(cfg: TrainConfig) -> ConnectomeConfig:
    """``config/connectome.yaml`` with the training config's ``connectome`` overrides merged in."""
    merged = merge_config(load_config("connectome"), cfg.connectome)
    return build(ConnectomeConfig, merged, "config/connectome.yaml (+ the training config's connectome)")


def config_digest(cfg: dict[str, Any]) -> str:
    """sha256 of the config's canonical JSON (a resumed run must have the same one)."""
    return hashlib.sha256(json.dumps(cfg, sort_keys=True).encode()).hexdigest()


def beta_at(cfg: TrainConfig, iteration: int) -> float:
    """Teacher share of the executed action at ``iteration`` (linear decay, then constant)."""
    mix = cfg.mixing
    b0, b1, n = float(mix.beta_start), float(mix.beta_end), max(1, int(mix.decay_iterations))
    return b1 if iteration >= n else b0 + (b1 - b0) * iteration / n


def core_connectome(cfg: TrainConfig) -> Any:
    """The training core's support: the connectome of :func:`connectome_config`, or its resource-matched
    control when the config names one (``control: {name, seed, options}``, :mod:`fly_g1_policy.controls`)."""
    from fly_g1_policy.connectome import build_connectome
    from fly_g1_policy.controls import make_control

    con = build_connectome(connectome_config(cfg))
    ctl = cfg.control
    if ctl is None:
        return con
    return make_control(con, str(ctl.name), int(ctl.seed), **(ctl.options or {}))
