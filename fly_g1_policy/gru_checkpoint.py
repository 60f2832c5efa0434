"""ONNX checkpoint of the GRU arm (:mod:`fly_g1_policy.gru_core`): metadata, graph, params recovery, counts.

The file format is the T_graph checkpoint's (:mod:`fly_g1_policy.checkpoint`: the same inputs p, depth,
beta, h and outputs a, beta_next, h_next, z, float32, h of shape [1, H]), built with ``onnx.helper``: the
shared upstream / projection nodes, then the core GRUCell as explicit Gemm / Sigmoid / Tanh nodes (gates
r, g, n: ``n = tanh(gi_n + r * gh_n)``, torch ``GRUCell``) and the dense readout. Metadata ``core`` is
``gru``; ``labels`` give every hidden unit the one class and group ``GRU``; ``parameters`` records H, the
GRU core's trainable parameter count and the graph core's count it is matched to. The graph-only metadata
(alpha range, MN indices, signs, somata, edges) is absent.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import onnx
from onnx import helper, numpy_helper

from fly_g1_policy.connectome import Connectome
from fly_g1_policy.gru_core import ARRAY_FIELDS, KIND, GRUParams, matched_counts
from fly_g1_policy.onnx_graph import FORMAT, CheckpointError, initializer, policy_model, upstream_nodes
from fly_g1_policy.schemas import CoreConfig

REQUIRED_METADATA: tuple[str, ...] = (
    "format", "core", "interface", "sizes", "labels", "parameters", "provenance",
)  # fmt: skip
LABEL = "GRU"
"""The class and group name of every hidden unit."""


def build_metadata(
    params: GRUParams,
    connectome: Connectome,
    interface_metadata: dict[str, Any],
    cfg: CoreConfig,
    provenance: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The metadata of a GRU checkpoint matched to the graph core on ``connectome``."""
    counts = matched_counts(connectome, cfg)
    if params.n != counts["hidden"]:
        raise CheckpointError(
            f"GRU core of {params.n} units is not the one matched to this connectome (H = {counts['hidden']})"
        )
    sz = cfg.sizes
    h, m, n_a = params.n, params.n_beta, int(params.C.shape[0])
    prov = dict(connectome.provenance)
    prov.update(provenance or {})
    prov["params_sha256"] = params.sha256()
    prov["matched_support_sha256"] = connectome.edge_hash()
    return {
        "format": FORMAT,
        "core": KIND,
        "interface": interface_metadata,
        "sizes": {
            "n_states": h,
            "n_obs": params.n_obs,
            "n_proj": params.n_proj,
            "n_z": params.n_z,
            "n_beta": params.n_beta,
            "depth_shape": list(sz.depth_shape),
            "n_depth_features": int(params.E_d.shape[0]),
            "n_actions": n_a,
            "n_readout": h,
            "n_actuators": int(sz.n_actuators),
        },
        "io": {
            "inputs": {"p": [1, params.n_obs], "depth": [1, *sz.depth_shape], "beta": [1, m], "h": [1, h]},
            "outputs": {"a": [1, n_a], "beta_next": [1, m], "h_next": [1, h], "z": [1, params.n_z]},
            "depth_layout": "normalised depth, row-major [1, 36, 32], flattened to 1152 inside the graph",
            "dtype": "float32",
        },
        "labels": {
            "class_names": [LABEL],
            "class_of_entry": "0" * h,
            "group_names": [LABEL],
            "group_of_entry": [0] * h,
            "region_names": [LABEL],
            "region_of_entry": "0" * h,
            "ids": list(range(h)),
        },
        "parameters": {
            "hidden": h,
            "gru_core": params.core_parameter_count(),
            "graph_core": counts["graph_core"],
            "rule": "H minimises |3H(n_proj + H) + 6H + n_actions H + n_actions - graph core count|",
        },
        "provenance": prov,
    }


def build_model(params: GRUParams, metadata: dict[str, Any], cfg: CoreConfig) -> onnx.ModelProto:
    """The ONNX graph of one GRU-arm policy call; float32, opset from config."""
    h, m = params.n, params.n_beta
    inits = [initializer(k, getattr(params, k)) for k in ARRAY_FIELDS]
    inits += [
        initializer("one", np.array(1.0)),
        initializer("depth_flat_shape", np.array([1, params.depth_size]), np.int64),
        initializer("gru_split", np.array([m, m, m]), np.int64),
        initializer("core_split", np.array([h, h, h]), np.int64),
    ]
    N = helper.make_node
    nodes = [
        *upstream_nodes(),
        # core: h' = GRUCell(u, h)
        N("Gemm", ["u", "Wc_ih", "bc_ih"], ["ci"], transB=1),
        N("Gemm", ["h", "Wc_hh", "bc_hh"], ["ch"], transB=1),
        N("Split", ["ci", "core_split"], ["ci_r", "ci_g", "ci_n"], axis=1),
        N("Split", ["ch", "core_split"], ["ch_r", "ch_g", "ch_n"], axis=1),
        N("Add", ["ci_r", "ch_r"], ["cr_pre"]),
        N("Sigmoid", ["cr_pre"], ["cr"]),
        N("Add", ["ci_g", "ch_g"], ["cg_pre"]),
        N("Sigmoid", ["cg_pre"], ["cg"]),
        N("Mul", ["cr", "ch_n"], ["cr_ch_n"]),
        N("Add", ["ci_n", "cr_ch_n"], ["ccand_pre"]),
        N("Tanh", ["ccand_pre"], ["ccand"]),
        N("Sub", ["one", "cg"], ["one_minus_cg"]),
        N("Mul", ["one_minus_cg", "ccand"], ["h_a"]),
        N("Mul", ["cg", "h"], ["h_b"]),
        N("Add", ["h_a", "h_b"], ["h_next"]),
        # readout of every hidden unit
        N("Gemm", ["h_next", "C", "b_C"], ["a"], transB=1),
    ]
    doc = "T_graph controller interface (core gru): projection, dense GRUCell core, dense readout"
    sizes = (params.n_obs, m, h, int(params.C.shape[0]), params.n_z)
    return policy_model(nodes, inits, sizes, cfg, doc, metadata)


def params_from_model(model: onnx.ModelProto, path: Path) -> GRUParams:
    """The float64 :class:`GRUParams` of a GRU checkpoint's initializers."""
    arrays = {t.name: numpy_helper.to_array(t) for t in model.graph.initializer}
    missing = [k for k in ARRAY_FIELDS if k not in arrays]
    if missing:
        raise CheckpointError(f"{path}: missing initializers {missing}")
    return GRUParams(**{k: arrays[k].astype(np.float64) for k in ARRAY_FIELDS})


def component_counts(params: GRUParams, metadata: dict[str, Any], h_shape: list[Any], file_size: int) -> dict:
    """Component counts of a GRU checkpoint (the graph-only entries are absent)."""
    n_act = int(params.C.shape[0])
    total = int(metadata["sizes"]["n_actuators"])
    return {
        "states": int(h_shape[1]),
        "size_core_gru": int(params.Wc_ih.size + params.bc_ih.size + params.Wc_hh.size + params.bc_hh.size),
        "size_P": int(params.P.size),
        "size_C": int(params.C.size),
        "readout_states": params.n,
        "core_parameters": params.core_parameter_count(),
        "matched_graph_core_parameters": int(metadata["parameters"]["graph_core"]),
        "actuators_policy": n_act,
        "actuators_held": total - n_act,
        "actuators_total": total,
        "file_bytes": file_size,
    }
