"""Controllers behind one interface (:class:`fly_g1_sim.runner.Controller`): t_graph, reference, hold.

Every controller maps its raw action through :mod:`fly_g1_sim.interface` (never a copy of the map), so
the headless runner, training and policy_node drive the body identically.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fly_g1_policy.t_graph import TGraph
from fly_g1_sim.config import load_config, repo_root
from fly_g1_sim.controllers_basic import HoldController
from fly_g1_sim.interface import targets_from_action15
from fly_g1_sim.runner import ControllerOutput, Observation

CONTROLLERS = ("t_graph", "reference", "r1", "fastsac", "hold")
"""``reference`` is the study's reference: the kind named by ``reference`` in config/models.yaml (``r1`` = the
privileged PPO reference models/r1.onnx, ``fastsac`` = the blind pretrained walker)."""
REFERENCE_KINDS = ("r1", "fastsac")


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
        self.last_p: np.ndarray | None = None

    def reset(self) -> None:
        self.tgraph.reset()
        self.last_z[:] = 0.0
        self.last_p = None

    def act(self, obs: Observation) -> ControllerOutput:
        self.last_p = obs.p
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


def default_checkpoint() -> Path:
    """The shipped T_graph checkpoint named in config/models.yaml."""
    return resolve_checkpoint(load_config("models")["t_graph"])


def reference_kind() -> str:
    """What ``reference`` means now (config/models.yaml ``reference``: r1 | fastsac)."""
    kind = str(load_config("models").get("reference", "fastsac"))
    if kind not in REFERENCE_KINDS:
        raise ValueError(f"config/models.yaml reference must be one of {REFERENCE_KINDS}, got '{kind}'")
    return kind


def model_file(kind: str, checkpoint: str = "") -> Path | None:
    """The model file a controller kind loads (None for hold); ``reference`` resolved first."""
    if kind == "reference":
        kind = reference_kind()
    if kind == "t_graph":
        return resolve_checkpoint(checkpoint) if checkpoint else default_checkpoint()
    if kind == "r1":
        return resolve_checkpoint(checkpoint or str(load_config("models")["r1"]))
    if kind == "fastsac":
        from fly_g1_policy.reference import reference_model_file

        if checkpoint:
            raise ValueError("the fastsac walker loads from its package; leave checkpoint empty")
        return reference_model_file()
    return None


def make_controller(kind: str, checkpoint: str = "", reset_state_every_call: bool = False):
    """Build a controller by name (:data:`CONTROLLERS`); ValueError for others."""
    if kind not in CONTROLLERS:
        raise ValueError(f"unknown controller '{kind}' (valid: {', '.join(CONTROLLERS)})")
    if reset_state_every_call and kind != "t_graph":
        raise ValueError("the motor-state reset needs controller t_graph")
    path = model_file(kind, checkpoint)
    if kind == "t_graph":
        return TGraphController(path, reset_state_every_call=reset_state_every_call)
    if kind == "reference":
        kind = reference_kind()
    if kind == "r1":
        from fly_g1_policy.r1 import R1Walker

        return R1Walker(path)
    if kind == "fastsac":
        from fly_g1_policy.reference import ReferenceWalker

        return ReferenceWalker()
    if kind == "hold":
        return HoldController()
    raise ValueError(f"unknown controller '{kind}' (valid: {', '.join(CONTROLLERS)})")
