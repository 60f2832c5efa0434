"""ONNX checkpoint of the T_graph controller: export from Params, load with metadata, component counts,
and the float64-vs-float32 numerical check (paper, "Provenance").

The graph is built directly with ``onnx.helper`` (no torch). One call maps
``p [1,82], depth [1,36,32], beta [1,256], h [1,n]`` to
``a [1,15], beta_next [1,256], h_next [1,n], z [1,128]``
(depth is the normalised array, row-major; it is flattened to 1152 inside the graph). The recurrence
``h W`` never stores W dense. Default layout ``ell`` (config ``onnx.sparse_layout``): in-edges padded per
target into in-degree buckets, ``GatherElements(h, index) * w -> ReduceSum`` per bucket -> scatter back by a
3609-entry inverse map (ONNX Runtime's Gather / ScatterElements take ~0.3 ms each on 101k edges; this takes
well under that). Layout ``scatter``: ``ScatterElements(zeros, dst, GatherElements(h, src) * w, 'add')``.
Metadata values are JSON strings. A checkpoint of metadata ``core: gru`` (the dense-GRU control arm,
:mod:`fly_g1_policy.gru_checkpoint`) has the same inputs and outputs; :func:`load_checkpoint` recovers its
GRUParams, and :func:`component_counts` / :func:`numerical_check` take either kind.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import onnxruntime as ort
from onnx import helper, numpy_helper

from fly_g1_policy.connectome import Connectome
from fly_g1_policy.core import Params
from fly_g1_policy.cores import step, zero_state
from fly_g1_policy.gru_core import GRUParams
from fly_g1_policy.onnx_graph import (
    FORMAT,
    INPUTS,
    OUTPUTS,
    CheckpointError,
    initializer,
    policy_model,
    upstream_nodes,
)
from fly_g1_policy.schemas import CoreConfig
from fly_g1_sim.typed_config import load

REQUIRED_METADATA: tuple[str, ...] = (
    "format", "core", "interface", "sizes", "alpha_range", "labels", "mn_indices", "signs", "soma", "edges",
    "provenance",
)  # fmt: skip
# Float parameters stored as initializers under their Params names.
FLOAT_FIELDS: tuple[str, ...] = (
    "P", "b_P", "B", "b", "theta", "C", "b_C", "E_d", "b_E", "W_ih", "b_ih", "W_hh", "b_hh", "Q", "b_z",
)  # fmt: skip


@dataclass
class Checkpoint:
    """A loaded checkpoint: ONNX Runtime session, parsed metadata and the recovered float64 Params."""

    path: Path
    session: ort.InferenceSession
    metadata: dict[str, Any]
    params: Params | GRUParams
    """The graph core's Params, or GRUParams for a checkpoint of metadata ``core: gru``."""
    file_size: int = 0
    sha256: str = ""
    input_shapes: dict[str, list[Any]] = field(default_factory=dict)

    def run(
        self, p: np.ndarray, depth: np.ndarray | None, beta: np.ndarray, h: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One float32 call; inputs of any float dtype, single rows or [1, ...]. Returns (a, beta', h', z)."""
        d = np.zeros(self.input_shapes["depth"], np.float32) if depth is None else depth
        feeds = {
            "p": np.asarray(p, np.float32).reshape(self.input_shapes["p"]),
            "depth": np.asarray(d, np.float32).reshape(self.input_shapes["depth"]),
            "beta": np.asarray(beta, np.float32).reshape(self.input_shapes["beta"]),
            "h": np.asarray(h, np.float32).reshape(self.input_shapes["h"]),
        }
        a, beta_next, h_next, z = self.session.run(list(OUTPUTS), feeds)
        return a, beta_next, h_next, z


# ----------------------------------------------------------------------------------------------------------
# Export
# ----------------------------------------------------------------------------------------------------------


def _sign_string(signs: np.ndarray) -> str:
    return "".join({1: "+", -1: "-", 0: "0"}[int(s)] for s in signs)


def _parse_signs(text: str) -> np.ndarray:
    return np.array([{"+": 1, "-": -1, "0": 0}[ch] for ch in text], dtype=np.int8)


def build_metadata(
    params: Params,
    connectome: Connectome,
    interface_metadata: dict[str, Any],
    cfg: CoreConfig,
    provenance: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The metadata mapping written to ``metadata_props`` (one JSON value per key)."""
    if connectome.n != params.n or not np.array_equal(connectome.src, params.src):
        raise CheckpointError("params were not initialised on this connectome (size or support differ)")
    sz = cfg.sizes
    w32 = params.w_values().astype(np.float32)
    cls_names = connectome.class_names
    grp_names = connectome.group_names
    reg_names = sorted(set(connectome.region.tolist()))
    reg_lookup = {r: i for i, r in enumerate(reg_names)}
    prov = dict(connectome.provenance)
    prov.update(provenance or {})
    prov["params_sha256"] = params.sha256()
    return {
        "format": FORMAT,
        "core": cfg.core_name,
        "interface": interface_metadata,
        "sizes": {
            "n_states": params.n,
            "n_obs": params.n_obs,
            "n_proj": int(params.P.shape[0]),
            "n_z": params.n_z,
            "n_beta": params.n_beta,
            "depth_shape": list(sz.depth_shape),
            "n_depth_features": int(params.E_d.shape[0]),
            "n_actions": int(params.C.shape[0]),
            "n_readout": int(params.mn_idx.shape[0]),
            "n_actuators": int(sz.n_actuators),
            "nnz_W": params.nnz,
        },
        "io": {
            "inputs": {
                "p": [1, params.n_obs],
                "depth": [1, *sz.depth_shape],
                "beta": [1, params.n_beta],
                "h": [1, params.n],
            },
            "outputs": {
                "a": [1, int(params.C.shape[0])],
                "beta_next": [1, params.n_beta],
                "h_next": [1, params.n],
                "z": [1, params.n_z],
            },
            "depth_layout": "normalised depth, row-major [1, 36, 32], flattened to 1152 inside the graph",
            "dtype": "float32",
        },
        "alpha_range": [params.alpha_lo, params.alpha_hi],
        "labels": {
            "class_names": cls_names,
            "class_of_entry": "".join(str(i) for i in connectome.class_index()),
            "group_names": grp_names,
            "group_of_entry": connectome.group_index().tolist(),
            "region_names": reg_names,
            "region_of_entry": "".join(str(reg_lookup[r]) for r in connectome.region.tolist()),
            "ids": connectome.ids.tolist(),
        },
        "mn_indices": params.mn_idx.tolist(),
        "signs": {
            "annotation": _sign_string(connectome.sign),
            "dale": _sign_string(params.dale.astype(np.int64)),
            "unsigned_rule": "excitatory" if connectome.unsigned_rule > 0 else "inhibitory",
        },
        "soma": {
            "units": "um",
            "decimals": 1,
            "xyz": np.round(connectome.soma, 1).ravel().tolist(),
        },
        "edges": {
            "nnz": params.nnz,
            "support_sha256": connectome.edge_hash(),
            "values_float32_sha256": hashlib.sha256(w32.tobytes()).hexdigest(),
            "order": "sorted by (src, dst); src = presynaptic row, dst = postsynaptic column",
        },
        "provenance": prov,
    }


def ell_layout(params: Params, growth: float) -> dict[str, Any]:
    """Bucketed padded-row (ELL) layout of W^T for the ONNX recurrence.

    Targets with in-degree > 0 are grouped into buckets of padded width ``ceil(growth**k)`` (the smallest
    width >= in-degree); each bucket is a dense [count, width] block of source indices (padding points at
    an appended zero state, index n) and signed values (padding 0). Returns the flat index / value rows,
    the bucket list [(count, width)], the target of each block row, and the inverse map target -> row
    (rows = number of non-empty targets points at an appended zero).
    """
    n = params.n
    deg = np.bincount(params.dst, minlength=n)
    widths = []
    k = 0
    while not widths or widths[-1] < deg.max():
        w = int(np.ceil(growth**k))
        if not widths or w > widths[-1]:
            widths.append(w)
        k += 1
    widths_a = np.array(widths)
    order = np.lexsort((params.src, params.dst))
    src_t, w_t = params.src[order], params.w_values()[order]
    start = np.concatenate([[0], np.cumsum(deg)])
    active = np.flatnonzero(deg > 0)
    bucket = np.searchsorted(widths_a, deg[active])
    idx_parts, val_parts, targets, buckets = [], [], [], []
    for bi in np.unique(bucket):
        tg = active[bucket == bi]
        width = int(widths_a[bi])
        idx = np.full((tg.shape[0], width), n, dtype=np.int64)
        val = np.zeros((tg.shape[0], width))
        for r, j in enumerate(tg):
            d = deg[j]
            idx[r, :d] = src_t[start[j] : start[j] + d]
            val[r, :d] = w_t[start[j] : start[j] + d]
        idx_parts.append(idx.ravel())
        val_parts.append(val.ravel())
        targets.append(tg)
        buckets.append((int(tg.shape[0]), width))
    targets_a = np.concatenate(targets)
    inverse = np.full(n, targets_a.shape[0], dtype=np.int64)
    inverse[targets_a] = np.arange(targets_a.shape[0])
    return {
        "index": np.concatenate(idx_parts),
        "value": np.concatenate(val_parts),
        "buckets": buckets,
        "targets": targets_a,
        "inverse": inverse,
    }


def _recurrence_nodes(params: Params, cfg: CoreConfig) -> tuple[list, list, dict[str, Any]]:
    """Nodes computing ``hW`` [1, n] from ``h`` [1, n], their initializers and the edge-layout metadata."""
    N = helper.make_node
    n, nnz = params.n, params.nnz
    layout = cfg.onnx.sparse_layout
    if nnz == 0:  # W = 0 (the no-recurrence control): hW is zero
        inits = [initializer("zeros_n", np.zeros((1, n)))]
        return [N("Mul", ["h", "zeros_n"], ["hW"])], inits, {"layout": "empty"}
    if layout == "scatter":
        inits = [
            initializer("edge_src", params.src.reshape(1, nnz), np.int32),
            initializer("edge_dst", params.dst.reshape(1, nnz), np.int32),
            initializer("edge_w", params.w_values()),
            initializer("zeros_n", np.zeros((1, n))),
        ]
        nodes = [
            N("GatherElements", ["h", "edge_src"], ["h_src"], axis=1),
            N("Mul", ["h_src", "edge_w"], ["msg"]),
            N("ScatterElements", ["zeros_n", "edge_dst", "msg"], ["hW"], axis=1, reduction="add"),
        ]
        return nodes, inits, {"layout": "scatter"}
    if layout != "ell":
        raise CheckpointError(f"unknown onnx.sparse_layout {layout!r}")
    ell = ell_layout(params, float(cfg.onnx.ell_growth))
    sizes = [c * w for c, w in ell["buckets"]]
    inits = [
        initializer("ell_index", ell["index"].reshape(1, -1), np.int32),
        initializer("ell_value", ell["value"].reshape(1, -1)),
        initializer("ell_split", np.array(sizes), np.int64),
        initializer("ell_inverse", ell["inverse"].reshape(1, n), np.int32),
        initializer("zero_1", np.zeros((1, 1))),
    ]
    parts = [f"ell_part{i}" for i in range(len(sizes))]
    nodes = [
        N("Concat", ["h", "zero_1"], ["h_ext"], axis=1),
        N("GatherElements", ["h_ext", "ell_index"], ["h_src"], axis=1),
        N("Mul", ["h_src", "ell_value"], ["msg"]),
        N("Split", ["msg", "ell_split"], parts, axis=1),
    ]
    sums = []
    for i, (count, width) in enumerate(ell["buckets"]):
        inits.append(initializer(f"ell_shape{i}", np.array([count, width]), np.int64))
        nodes.append(N("Reshape", [parts[i], f"ell_shape{i}"], [f"ell_block{i}"]))
        nodes.append(N("ReduceSum", [f"ell_block{i}", "ell_axis1"], [f"ell_sum{i}"], keepdims=0))
        sums.append(f"ell_sum{i}")
    inits.append(initializer("ell_axis1", np.array([1]), np.int64))
    inits.append(initializer("ell_row_shape", np.array([1, -1]), np.int64))
    nodes += [
        N("Concat", sums, ["ell_rows"], axis=0),
        N("Reshape", ["ell_rows", "ell_row_shape"], ["ell_rows_2d"]),
        N("Concat", ["ell_rows_2d", "zero_1"], ["ell_rows_ext"], axis=1),
        N("GatherElements", ["ell_rows_ext", "ell_inverse"], ["hW"], axis=1),
    ]
    meta = {"layout": "ell", "ell_buckets": ell["buckets"], "ell_targets": ell["targets"].tolist()}
    return nodes, inits, meta


def build_model(params: Params, metadata: dict[str, Any], cfg: CoreConfig) -> onnx.ModelProto:
    """The ONNX graph of one policy call (see module docstring); float32, opset from config."""
    n, m = params.n, params.n_beta
    inits = [initializer(k, getattr(params, k)) for k in FLOAT_FIELDS]
    rec_nodes, rec_inits, rec_meta = _recurrence_nodes(params, cfg)
    inits += rec_inits
    inits += [
        initializer("mn_idx", params.mn_idx, np.int64),
        initializer("alpha_lo", np.array(params.alpha_lo)),
        initializer("alpha_span", np.array(params.alpha_hi - params.alpha_lo)),
        initializer("one", np.array(1.0)),
        initializer("depth_flat_shape", np.array([1, params.depth_size]), np.int64),
        initializer("gru_split", np.array([m, m, m]), np.int64),
    ]
    N = helper.make_node
    nodes = [
        *upstream_nodes(),
        # core (eq. core): sparse h W + dense u B + b
        *rec_nodes,
        N("Gemm", ["u", "B", "b"], ["uB_b"]),
        N("Add", ["hW", "uB_b"], ["drive"]),
        N("Relu", ["drive"], ["act"]),
        N("Sigmoid", ["theta"], ["sig_theta"]),
        N("Mul", ["alpha_span", "sig_theta"], ["alpha_off"]),
        N("Add", ["alpha_lo", "alpha_off"], ["alpha"]),
        N("Sub", ["one", "alpha"], ["one_minus_alpha"]),
        N("Mul", ["one_minus_alpha", "h"], ["h_keep"]),
        N("Mul", ["alpha", "act"], ["h_new"]),
        N("Add", ["h_keep", "h_new"], ["h_next"]),
        # readout (eq. readout)
        N("Gather", ["h_next", "mn_idx"], ["h_mn"], axis=1),
        N("Gemm", ["h_mn", "C", "b_C"], ["a"], transB=1),
    ]
    metadata = {**metadata, "edges": {**metadata["edges"], **rec_meta}}
    doc = "T_graph controller (core ei_graph): projection, sparse Dale-signed core, MN readout"
    sizes = (params.n_obs, m, n, int(params.C.shape[0]), params.n_z)
    return policy_model(nodes, inits, sizes, cfg, doc, metadata)


def export_checkpoint(
    params: Params | GRUParams,
    connectome: Connectome,
    path: str | Path,
    interface_metadata: dict[str, Any],
    cfg: CoreConfig | None = None,
    provenance: dict[str, Any] | None = None,
) -> Path:
    """Write the float32 ONNX checkpoint of ``params`` to ``path``; returns the path.

    GRUParams are written as a GRU checkpoint (:mod:`fly_g1_policy.gru_checkpoint`) matched to the graph
    core on ``connectome``.

    Args:
        interface_metadata: robot-side interface (observation layout and scales, action scale/clip/offsets,
            hold targets, gains...), any JSON-serialisable mapping, stored verbatim under ``interface``.
        provenance: extra provenance entries (merged over the connectome's).
    """
    cfg = load("core") if cfg is None else cfg
    try:
        json.dumps(interface_metadata)
    except TypeError as exc:
        raise CheckpointError(f"interface_metadata is not JSON-serialisable: {exc}") from exc
    if isinstance(params, GRUParams):
        from fly_g1_policy import gru_checkpoint

        meta = gru_checkpoint.build_metadata(params, connectome, interface_metadata, cfg, provenance)
        model = gru_checkpoint.build_model(params, meta, cfg)
    else:
        meta = build_metadata(params, connectome, interface_metadata, cfg, provenance)
        model = build_model(params, meta, cfg)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(model, str(path))
    return path


# ----------------------------------------------------------------------------------------------------------
# Load
# ----------------------------------------------------------------------------------------------------------


def make_session(model_bytes: bytes) -> ort.InferenceSession:
    """ONNX Runtime CPU session with one intra-op and one inter-op thread (sequential execution)."""
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    so.log_severity_level = 3
    return ort.InferenceSession(model_bytes, sess_options=so, providers=["CPUExecutionProvider"])


def _edges_from_model(arrays: dict[str, np.ndarray], meta: dict[str, Any], n: int, path: Path) -> tuple:
    """(src, dst, signed values) in canonical (src, dst) order, from either recurrence layout."""
    layout = meta["edges"].get("layout")
    if layout == "empty":
        empty = np.empty(0, np.int64)
        return empty, empty, np.empty(0)
    if layout == "scatter":
        need = ("edge_src", "edge_dst", "edge_w")
    elif layout == "ell":
        need = ("ell_index", "ell_value")
    else:
        raise CheckpointError(f"{path}: unknown edge layout {layout!r} in metadata")
    missing = [k for k in need if k not in arrays]
    if missing:
        raise CheckpointError(f"{path}: missing initializers {missing}")
    if layout == "scatter":
        src = arrays["edge_src"].astype(np.int64).ravel()
        dst = arrays["edge_dst"].astype(np.int64).ravel()
        val = arrays["edge_w"].astype(np.float64).ravel()
    else:
        index = arrays["ell_index"].astype(np.int64).ravel()
        value = arrays["ell_value"].astype(np.float64).ravel()
        targets = np.asarray(meta["edges"]["ell_targets"], dtype=np.int64)
        row_dst, row_width = [], []
        r = 0
        for count, width in meta["edges"]["ell_buckets"]:
            row_dst.append(targets[r : r + count])
            row_width.append(np.full(count, width))
            r += count
        slot_dst = np.repeat(np.concatenate(row_dst), np.concatenate(row_width))
        real = index != n
        src, dst, val = index[real], slot_dst[real], value[real]
    order = np.lexsort((dst, src))
    return src[order], dst[order], val[order]


def _params_from_model(model: onnx.ModelProto, meta: dict[str, Any], path: Path) -> Params:
    arrays = {t.name: numpy_helper.to_array(t) for t in model.graph.initializer}
    missing = [k for k in (*FLOAT_FIELDS, "mn_idx") if k not in arrays]
    if missing:
        raise CheckpointError(f"{path}: missing initializers {missing}")
    n = int(arrays["b"].shape[0])
    src, dst, w = _edges_from_model(arrays, meta, n, path)
    dale = _parse_signs(meta["signs"]["dale"]).astype(np.float64)
    if np.any(w * dale[src] < 0):
        raise CheckpointError(f"{path}: edge values disagree with the Dale signs in metadata")
    lo, hi = (float(x) for x in meta["alpha_range"])
    return Params(
        **{k: arrays[k].astype(np.float64) for k in FLOAT_FIELDS},
        src=src,
        dst=dst,
        w_mag=np.abs(w),
        dale=dale,
        mn_idx=arrays["mn_idx"].astype(np.int64).ravel(),
        alpha_lo=lo,
        alpha_hi=hi,
    )


def _core_name(props: dict[str, str]) -> Any:
    """The metadata ``core`` value (None when absent or not JSON)."""
    try:
        return json.loads(props.get("core", "null"))
    except json.JSONDecodeError:
        return None


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Load a T_graph checkpoint: session (1 thread), parsed metadata and recovered float64 Params
    (GRUParams for metadata ``core: gru``).

    Raises CheckpointError naming the file when it is missing, not ONNX, or lacks required inputs,
    outputs or metadata.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    data = path.read_bytes()
    try:
        model = onnx.load_from_string(data)
        onnx.checker.check_model(model)
    except Exception as exc:  # protobuf and the checker raise various types
        raise CheckpointError(f"{path}: not a valid ONNX model ({type(exc).__name__}: {exc})") from exc
    ins = {v.name: v for v in model.graph.input}
    outs = {v.name for v in model.graph.output}
    missing_in = [k for k in INPUTS if k not in ins]
    missing_out = [k for k in OUTPUTS if k not in outs]
    if missing_in or missing_out:
        raise CheckpointError(f"{path}: lacks required inputs {missing_in} / outputs {missing_out}")
    props = {p.key: p.value for p in model.metadata_props}
    gru = _core_name(props) == "gru"
    if gru:
        from fly_g1_policy import gru_checkpoint
    required = gru_checkpoint.REQUIRED_METADATA if gru else REQUIRED_METADATA
    missing_meta = [k for k in required if k not in props]
    if missing_meta:
        raise CheckpointError(f"{path}: lacks required metadata {missing_meta}")
    try:
        meta = {k: json.loads(v) for k, v in props.items()}
    except json.JSONDecodeError as exc:
        raise CheckpointError(f"{path}: metadata value is not JSON ({exc})") from exc
    params = gru_checkpoint.params_from_model(model, path) if gru else _params_from_model(model, meta, path)
    try:
        session = make_session(data)
    except Exception as exc:  # onnxruntime raises its own exception types
        raise CheckpointError(f"{path}: ONNX Runtime cannot load the model ({exc})") from exc
    shapes = {v.name: [d.dim_value for d in v.type.tensor_type.shape.dim] for v in model.graph.input}
    return Checkpoint(
        path=path,
        session=session,
        metadata=meta,
        params=params,
        file_size=len(data),
        sha256=hashlib.sha256(data).hexdigest(),
        input_shapes=shapes,
    )


# ----------------------------------------------------------------------------------------------------------
# Component counts and numerical check
# ----------------------------------------------------------------------------------------------------------


def component_counts(ckpt: Checkpoint) -> dict[str, int]:
    """Component counts read from the checkpoint itself (initializers, input shapes, metadata)."""
    prm = ckpt.params
    if isinstance(prm, GRUParams):
        from fly_g1_policy import gru_checkpoint

        return gru_checkpoint.component_counts(prm, ckpt.metadata, ckpt.input_shapes["h"], ckpt.file_size)
    n_act = int(prm.C.shape[0])
    total = int(ckpt.metadata["sizes"]["n_actuators"])
    return {
        "states": int(ckpt.input_shapes["h"][1]),
        "nnz_W": int(np.count_nonzero(prm.w_values())),
        "support_W": prm.nnz,
        "diagonal_W": int(np.count_nonzero(prm.src == prm.dst)),
        "nnz_B": int(np.count_nonzero(prm.B)),
        "size_B": int(prm.B.size),
        "size_P": int(prm.P.size),
        "size_C": int(prm.C.size),
        "readout_states": int(prm.mn_idx.shape[0]),
        "actuators_policy": n_act,
        "actuators_held": total - n_act,
        "actuators_total": total,
        "file_bytes": ckpt.file_size,
    }


def format_component_counts(counts: dict[str, int]) -> str:
    """Pretty table of :func:`component_counts`."""
    labels = {
        "states": "recurrent core states",
        "nnz_W": "non-zero recurrent weights W",
        "support_W": "support of W (edge list)",
        "diagonal_W": "diagonal entries of W",
        "nnz_B": "non-zero input weights B",
        "size_B": "size of B",
        "size_P": "size of projection P",
        "size_C": "size of readout C",
        "readout_states": "readout (MN) states",
        "actuators_policy": "policy actuators",
        "actuators_held": "held actuators",
        "actuators_total": "actuators (body)",
        "file_bytes": "checkpoint bytes",
        "size_core_gru": "size of the core GRU",
        "core_parameters": "trainable core parameters",
        "matched_graph_core_parameters": "graph core parameters matched",
    }
    return "\n".join(f"  {labels.get(k, k):<32} {v:>12,}" for k, v in counts.items())


def numerical_check(
    ckpt: Checkpoint,
    params: Params | GRUParams | None = None,
    n_calls: int | None = None,
    seed: int | None = None,
    p_std: float | None = None,
) -> dict[str, float]:
    """float64 reference vs ONNX Runtime float32 over recorded inputs.

    A short float64 rollout (random p ~ N(0, p_std), zero depth) from zero state records each call's
    inputs; each recorded input is fed to ONNX Runtime and its outputs compared with the float64 ones.
    ``params`` defaults to the checkpoint's recovered Params. Returns max |error| per output.
    """
    chk = load("core").numerical_check
    n_calls = int(chk.n_calls if n_calls is None else n_calls)
    rng = np.random.default_rng(int(chk.seed if seed is None else seed))
    p_std = float(chk.p_std if p_std is None else p_std)
    prm = ckpt.params if params is None else params
    beta, h = zero_state(prm)
    depth = np.zeros(prm.depth_size)
    err = {"h": 0.0, "a": 0.0, "beta": 0.0, "z": 0.0}
    for _ in range(n_calls):
        p = rng.normal(0.0, p_std, prm.n_obs)
        a, beta_n, h_n, z = step(prm, p, depth, beta, h)
        a32, beta32, h32, z32 = ckpt.run(p, depth, beta, h)
        for key, ref, got in (("h", h_n, h32), ("a", a, a32), ("beta", beta_n, beta32), ("z", z, z32)):
            err[key] = max(err[key], float(np.abs(got.astype(np.float64).ravel() - ref).max()))
        beta, h = beta_n, h_n
    return {"max_err_h": err["h"], "max_err_a": err["a"], "max_err_beta": err["beta"], "max_err_z": err["z"],
            "n_calls": float(n_calls)}  # fmt: skip
