"""Core kinds: the one place a recurrent core of the controller is registered (train config ``core_kind``).

* ``ei_graph``: the connectome-shaped, Dale-signed sparse core (:mod:`fly_g1_policy.core`,
  :class:`fly_g1_policy.model.TGraphModel`), the default.
* ``gru``: the dense-GRU control of the same trainable parameter count (:mod:`fly_g1_policy.gru_core`,
  :class:`fly_g1_policy.model.GRUCoreModel`).

Each kind gives its float64 NumPy parameters (init, one call, zero state) and its torch module; this module
never imports torch itself (rollout workers use :func:`step` and :func:`zero_state`). The ONNX export and
load dispatch on the parameter type / metadata ``core`` (:mod:`fly_g1_policy.checkpoint`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fly_g1_policy import core, gru_core
from fly_g1_policy.connectome import Connectome
from fly_g1_policy.schemas import CoreConfig

DEFAULT_KIND = "ei_graph"
"""The kind of a config without ``core_kind`` (the shipped T_graph core)."""


@dataclass(frozen=True)
class CoreKind:
    """One core kind: parameters, NumPy call and the torch module."""

    name: str
    params_type: type
    init: Callable[[Connectome, int | None, CoreConfig | None], Any]
    """(connectome, seed, core config) -> params."""
    step: Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    """(params, p, depth, beta, h) -> (a, beta', h', z), float64."""
    zero_state: Callable[[Any], tuple[np.ndarray, np.ndarray]]
    model: Callable[[Any, CoreConfig], Any]
    """(params, core config) -> torch module with forward(p, depth, beta, h), zero_state, project_,
    to_params and the classmethod from_params."""


def _graph_model(params: core.Params, cfg: CoreConfig) -> Any:
    from fly_g1_policy.model import TGraphModel

    return TGraphModel.from_params(params)


def _gru_model(params: gru_core.GRUParams, cfg: CoreConfig) -> Any:
    from fly_g1_policy.model import GRUCoreModel

    return GRUCoreModel.from_params(params)


def _graph_init(con: Connectome, seed: int | None, cfg: CoreConfig | None) -> core.Params:
    return core.init_params(con, seed=seed, cfg=cfg)


def _gru_init(con: Connectome, seed: int | None, cfg: CoreConfig | None) -> gru_core.GRUParams:
    return gru_core.init_gru_params(con, seed=seed, cfg=cfg)


CORE_KINDS: dict[str, CoreKind] = {
    k.name: k
    for k in (
        CoreKind(DEFAULT_KIND, core.Params, _graph_init, core.step, core.zero_state, _graph_model),
        CoreKind(
            gru_core.KIND, gru_core.GRUParams, _gru_init, gru_core.step, gru_core.zero_state, _gru_model
        ),
    )
}
"""Core kind name -> :class:`CoreKind` (the names schemas.TrainConfig ``core_kind`` accepts)."""


def core_kind(name: str) -> CoreKind:
    """The kind ``name``; ValueError naming the known kinds otherwise."""
    if name not in CORE_KINDS:
        raise ValueError(f"unknown core kind '{name}' (known: {sorted(CORE_KINDS)})")
    return CORE_KINDS[name]


def kind_of(params: Any) -> CoreKind:
    """The kind whose parameter type ``params`` is; TypeError otherwise."""
    for kind in CORE_KINDS.values():
        if type(params) is kind.params_type:
            return kind
    raise TypeError(f"no core kind has parameters of type {type(params).__name__}")


def step(
    params: Any, p: np.ndarray, depth: np.ndarray | None, beta: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One policy call of the core kind of ``params`` (float64): (a, beta', h', z)."""
    return kind_of(params).step(params, p, depth, beta, h)


def zero_state(params: Any) -> tuple[np.ndarray, np.ndarray]:
    """(beta, h) zeros of the core kind of ``params``."""
    return kind_of(params).zero_state(params)
