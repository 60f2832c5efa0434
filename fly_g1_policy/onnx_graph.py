"""The parts of the policy-call ONNX graph that every core kind shares: the checkpoint format (inputs p,
depth, beta, h; outputs a, beta_next, h_next, z), the depth branch and projection nodes, and the checked
model around a core's nodes (:mod:`fly_g1_policy.checkpoint`, :mod:`fly_g1_policy.gru_checkpoint`)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from fly_g1_policy.schemas import CoreConfig

FORMAT = {"name": "fly_g1_t_graph", "version": 1}
INPUTS: tuple[str, ...] = ("p", "depth", "beta", "h")
OUTPUTS: tuple[str, ...] = ("a", "beta_next", "h_next", "z")


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, not ONNX, or lacks required inputs, outputs or metadata."""


def initializer(name: str, arr: np.ndarray, dtype: Any = np.float32) -> onnx.TensorProto:
    return numpy_helper.from_array(np.ascontiguousarray(arr, dtype=dtype), name=name)


def upstream_nodes() -> list[onnx.NodeProto]:
    """Nodes from the inputs ``depth``, ``p``, ``beta`` to ``beta_next``, ``z`` and the projection ``u``
    (initializers: the shared Params arrays, ``one``, ``depth_flat_shape``, ``gru_split``)."""
    N = helper.make_node
    return [
        # depth encoder and upstream GRU (eq. upstream)
        N("Reshape", ["depth", "depth_flat_shape"], ["d_flat"]),
        N("Gemm", ["d_flat", "E_d", "b_E"], ["e_pre"], transB=1),
        N("Tanh", ["e_pre"], ["e"]),
        N("Concat", ["e", "p"], ["x"], axis=1),
        N("Gemm", ["x", "W_ih", "b_ih"], ["gi"], transB=1),
        N("Gemm", ["beta", "W_hh", "b_hh"], ["gh"], transB=1),
        N("Split", ["gi", "gru_split"], ["gi_r", "gi_g", "gi_n"], axis=1),
        N("Split", ["gh", "gru_split"], ["gh_r", "gh_g", "gh_n"], axis=1),
        N("Add", ["gi_r", "gh_r"], ["r_pre"]),
        N("Sigmoid", ["r_pre"], ["r"]),
        N("Add", ["gi_g", "gh_g"], ["g_pre"]),
        N("Sigmoid", ["g_pre"], ["g"]),
        N("Mul", ["r", "gh_n"], ["r_gh_n"]),
        N("Add", ["gi_n", "r_gh_n"], ["cand_pre"]),
        N("Tanh", ["cand_pre"], ["cand"]),
        N("Sub", ["one", "g"], ["one_minus_g"]),
        N("Mul", ["one_minus_g", "cand"], ["beta_a"]),
        N("Mul", ["g", "beta"], ["beta_b"]),
        N("Add", ["beta_a", "beta_b"], ["beta_next"]),
        # descending bottleneck (eq. descending)
        N("Gemm", ["beta_next", "Q", "b_z"], ["z_pre"], transB=1),
        N("Relu", ["z_pre"], ["z"]),
        # projection (eq. projection)
        N("Concat", ["p", "z"], ["pz"], axis=1),
        N("Gemm", ["pz", "P", "b_P"], ["u"], transB=1),
    ]


def policy_model(
    nodes: list[onnx.NodeProto],
    inits: list[onnx.TensorProto],
    sizes: tuple[int, int, int, int, int],
    cfg: CoreConfig,
    doc: str,
    metadata: dict[str, Any],
) -> onnx.ModelProto:
    """The checked ONNX model of one policy call with the :data:`INPUTS` / :data:`OUTPUTS` of the
    checkpoint format; ``sizes`` = (n_obs, n_beta, n states, n_actions, n_z); metadata values as JSON."""
    n_obs, m, n, n_a, n_z = sizes
    f32 = TensorProto.FLOAT
    vi = helper.make_tensor_value_info
    graph = helper.make_graph(
        nodes,
        "t_graph",
        inputs=[
            vi("p", f32, [1, n_obs]),
            vi("depth", f32, [1, *cfg.sizes.depth_shape]),
            vi("beta", f32, [1, m]),
            vi("h", f32, [1, n]),
        ],
        outputs=[
            vi("a", f32, [1, n_a]),
            vi("beta_next", f32, [1, m]),
            vi("h_next", f32, [1, n]),
            vi("z", f32, [1, n_z]),
        ],
        initializer=inits,
    )
    ocfg = cfg.onnx
    model = helper.make_model(
        graph,
        opset_imports=[helper.make_opsetid("", int(ocfg.opset))],
        producer_name="fly_g1_policy",
        model_version=int(ocfg.model_version),
        doc_string=doc,
    )
    model.ir_version = int(ocfg.ir_version)
    for key, value in metadata.items():
        entry = model.metadata_props.add()
        entry.key = key
        entry.value = json.dumps(value, separators=(",", ":"))
    onnx.checker.check_model(model)
    return model
