"""Controllers behind one interface (:class:`fly_g1_sim.runner.Controller`): t_graph, reference, hold.

Every controller maps its raw action through :mod:`fly_g1_sim.interface` (never a copy of the map), so
the headless runner, training and policy_node drive the body identically.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fly_g1_policy.t_graph import TGraph
from fly_g1_sim.config import repo_root
from fly_g1_sim.controllers_basic import HoldController
from fly_g1_sim.interface import targets_from_action15
from fly_g1_sim.runner import Controller, ControllerOutput, Observation
from fly_g1_sim.typed_config import load


@dataclass(frozen=True)
class CoreLabels:
    """Index arrays for the class and group summaries of the core state (from checkpoint metadata)."""

    class_names: tuple[str, ...]
    class_of_entry: np.ndarray
    group_names: tuple[str, ...]
    group_of_entry: np.ndarray

    @classmethod
    def from_metadata(cls, metadata: dict) -> CoreLabels:
        labels = metadata["labels"]
        return cls(
            class_names=tuple(labels["class_names"]),
            class_of_entry=np.array([int(c) for c in labels["class_of_entry"]], dtype=np.intp),
            group_names=tuple(labels["group_names"]),
            group_of_entry=np.asarray(labels["group_of_entry"], dtype=np.intp),
        )

    def class_means(self, h: np.ndarray) -> np.ndarray:
        """Mean of h over each class (DN, IN, MN), shape (3,)."""
        return _group_mean(h, self.class_of_entry, len(self.class_names))

    def group_means(self, h: np.ndarray) -> np.ndarray:
        """Mean of h over each of the visualisation groups, shape (n_groups,)."""
        return _group_mean(h, self.group_of_entry, len(self.group_names))


def _group_mean(h: np.ndarray, index: np.ndarray, n: int) -> np.ndarray:
    sums = np.bincount(index, weights=np.asarray(h, dtype=np.float64), minlength=n)
    counts = np.bincount(index, minlength=n)
    return sums / np.maximum(counts, 1)


class TGraphController:
    """The ONNX T_graph core as a runner/ROS controller: p -> a (15) -> q* (29) via the study's action map.

    ``tgraph`` exposes the intervention hooks (reset h before every call, one-call substitutions,
    counterfactual probes). ``last_z`` and ``tgraph.h`` hold the latest bottleneck and core state.
    """

    name = "t_graph"

    def __init__(self, checkpoint: str | Path, reset_state_every_call: bool = False) -> None:
        self.tgraph = TGraph(checkpoint, reset_state_every_call=reset_state_every_call)
        self.labels = CoreLabels.from_metadata(self.tgraph.metadata)
        self.last_z = np.zeros(self.tgraph.metadata["sizes"]["n_z"], np.float32)

    def reset(self) -> None:
        self.tgraph.reset()
        self.last_z[:] = 0.0

    def act(self, obs: Observation) -> ControllerOutput:
        a, z = self.tgraph.step(obs.p)
        self.last_z = z
        raw = a.astype(np.float64)
        return ControllerOutput(raw_action=raw, targets=targets_from_action15(raw))


def resolve_checkpoint(path: str) -> Path:
    """A checkpoint path as given, or relative to the checkout / installed share directory."""
    candidate = Path(path).expanduser()
    if candidate.is_absolute() or candidate.exists():
        return candidate
    return repo_root() / candidate


@dataclass(frozen=True)
class ControllerSpec:
    """One controller kind: how it is built, what the figures call it and which model file it loads."""

    name: str
    label: str
    """Title of the kind in figures and reports."""
    build: Callable[[Path | None, bool], Controller]
    """(model file or None, reset the motor state before every call) -> controller."""
    models_key: str | None = None
    """The key of config/models.yaml naming the default checkpoint; None: no checkpoint file is given
    (a packaged model or none)."""
    packaged_model: Callable[[], Path] | None = None
    """The model file of a kind that loads from its package."""
    reference: bool = False
    """Whether config/models.yaml ``reference`` may name this kind (the study's reference)."""


def _build_t_graph(path: Path | None, reset: bool) -> Controller:
    return TGraphController(path, reset_state_every_call=reset)


def _build_r1(path: Path | None, reset: bool) -> Controller:
    from fly_g1_policy.r1 import R1Walker

    return R1Walker(path)


def _build_fastsac(path: Path | None, reset: bool) -> Controller:
    from fly_g1_policy.reference import ReferenceWalker

    return ReferenceWalker()


def _build_hold(path: Path | None, reset: bool) -> Controller:
    return HoldController()


def _fastsac_file() -> Path:
    from fly_g1_policy.reference import reference_model_file

    return reference_model_file()


REGISTRY: dict[str, ControllerSpec] = {
    s.name: s
    for s in (
        ControllerSpec("t_graph", "T_graph", _build_t_graph, models_key="t_graph"),
        ControllerSpec(
            "r1", "Reference R1 (PPO, privileged heights)", _build_r1, models_key="r1", reference=True
        ),
        ControllerSpec(
            "fastsac", "Reference walker (fastsac, blind; the paper: R1)", _build_fastsac,
            packaged_model=_fastsac_file, reference=True,
        ),
        ControllerSpec("hold", "Hold (spawn targets)", _build_hold),
    )
}  # fmt: skip
"""Every controller kind by name: the one place a new controller is added (its checkpoint default, if
any, goes into config/models.yaml under ``models_key``)."""

REFERENCE = "reference"
"""Alias of the study's reference: the kind named by config/models.yaml ``reference``."""
CONTROLLERS = ("t_graph", REFERENCE, *(n for n in REGISTRY if n != "t_graph"))
"""Every name :func:`make_controller` takes: the deployed core, :data:`REFERENCE`, the other kinds."""
REFERENCE_KINDS = tuple(n for n, s in REGISTRY.items() if s.reference)
"""Kinds config/models.yaml ``reference`` may name."""
CHECKPOINT_KINDS = tuple(n for n, s in REGISTRY.items() if s.models_key is not None)
"""Kinds built from a checkpoint file (what ``rl.evaluate`` and ``rl.select`` take)."""


def controller_label(kind: str) -> str:
    """The figure title of a controller kind (``reference`` resolved); unknown kinds are named as such."""
    if kind == REFERENCE:
        kind = reference_kind()
    spec = REGISTRY.get(kind)
    return spec.label if spec is not None else f"Reference ({kind})"


def default_checkpoint(kind: str = "t_graph") -> Path:
    """The default checkpoint of ``kind`` named in config/models.yaml (the shipped T_graph by default)."""
    key = REGISTRY[kind].models_key
    if key is None:
        raise ValueError(f"controller '{kind}' takes no checkpoint file")
    return resolve_checkpoint(str(getattr(load("models"), key)))


def reference_kind() -> str:
    """What ``reference`` means now (config/models.yaml ``reference``)."""
    kind = str(load("models").reference)
    if kind not in REFERENCE_KINDS:
        raise ValueError(f"config/models.yaml reference must be one of {REFERENCE_KINDS}, got '{kind}'")
    return kind


def model_file(kind: str, checkpoint: str = "") -> Path | None:
    """The model file a controller kind loads (None for one without); ``reference`` resolved first."""
    if kind == REFERENCE:
        kind = reference_kind()
    spec = REGISTRY.get(kind)
    if spec is None:
        return None
    if spec.models_key is not None:
        return resolve_checkpoint(checkpoint) if checkpoint else default_checkpoint(kind)
    if checkpoint:
        raise ValueError(f"the {kind} controller loads from its package; leave checkpoint empty")
    return spec.packaged_model() if spec.packaged_model is not None else None


def make_controller(kind: str, checkpoint: str = "", reset_state_every_call: bool = False) -> Controller:
    """Build a controller by name (:data:`CONTROLLERS`); ValueError for others."""
    if kind not in CONTROLLERS:
        raise ValueError(f"unknown controller '{kind}' (valid: {', '.join(CONTROLLERS)})")
    if reset_state_every_call and kind != "t_graph":
        raise ValueError("the motor-state reset needs controller t_graph")
    path = model_file(kind, checkpoint)
    if kind == REFERENCE:
        kind = reference_kind()
    return REGISTRY[kind].build(path, reset_state_every_call)
