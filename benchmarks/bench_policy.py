"""Latency of one T_graph policy call: ONNX Runtime (float32, one thread) next to the float64 NumPy reference.

Run: ``python benchmarks/bench_policy.py [checkpoint.onnx] [n_calls]`` (default ``models/t_graph_init.onnx``,
2000 calls). Prints the machine, p50/p99 latency in ms, whether the 0.2 ms p99 target is met, and the parts of
one call timed as subgraphs of the same checkpoint in the same run: the recurrence (``h -> hW``), the upstream
branch and projection (``p, depth, beta -> u, beta_next, z``), the recurrence of the same W in the other
export layout (``onnx.sparse_layout: scatter``) and the cost of one ``session.run`` itself (an Identity
model).
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without install

from fly_g1_policy.checkpoint import _recurrence_nodes, make_session
from fly_g1_policy.core import step, zero_state
from fly_g1_policy.t_graph import TGraph
from fly_g1_sim.config import repo_root
from fly_g1_sim.typed_config import load

TARGET_P99_MS = 0.2
PARTS: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("recurrence h -> hW", ("h",), ("hW",)),
    ("upstream + projection", ("p", "depth", "beta"), ("u", "beta_next", "z")),
)
"""(label, subgraph inputs, subgraph outputs) of the parts of one call."""


def machine() -> str:
    """One line describing the CPU, core count and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}; {os.cpu_count()} logical cores; {platform.system()} {platform.release()}; "
        f"python {platform.python_version()}; numpy {np.__version__}; onnxruntime {ort.__version__}"
    )


def percentiles(fn, n_calls: int, warmup: int = 100) -> tuple[float, float]:
    """(p50, p99) wall time of ``fn()`` in ms."""
    for _ in range(warmup):
        fn()
    ts = np.empty(n_calls)
    for i in range(n_calls):
        t0 = time.perf_counter()
        fn()
        ts[i] = time.perf_counter() - t0
    return float(np.percentile(ts, 50) * 1e3), float(np.percentile(ts, 99) * 1e3)


def part_session(path: str, inputs: tuple[str, ...], outputs: tuple[str, ...]) -> ort.InferenceSession:
    """The checkpoint's subgraph from ``inputs`` to ``outputs`` in the controller's session options."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "part.onnx")
        onnx.utils.extract_model(path, out, list(inputs), list(outputs))
        return make_session(Path(out).read_bytes())


def layout_session(params, layout: str) -> ort.InferenceSession:
    """The recurrence ``h [1, n] -> hW [1, n]`` of ``params`` exported in ``layout`` (config ``core``)."""
    cfg = load("core")
    cfg = replace(cfg, onnx=replace(cfg.onnx, sparse_layout=layout))
    nodes, inits, _ = _recurrence_nodes(params, cfg)
    vi = helper.make_tensor_value_info
    n = params.n
    graph = helper.make_graph(
        nodes,
        "recurrence",
        [vi("h", TensorProto.FLOAT, [1, n])],
        [vi("hW", TensorProto.FLOAT, [1, n])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", int(cfg.onnx.opset))])
    model.ir_version = int(cfg.onnx.ir_version)
    return make_session(model.SerializeToString())


def run_overhead_session() -> ort.InferenceSession:
    """A one-node Identity model: the cost of ``session.run`` without work."""
    vi = helper.make_tensor_value_info
    graph = helper.make_graph(
        [helper.make_node("Identity", ["x"], ["y"])],
        "identity",
        [vi("x", TensorProto.FLOAT, [1, 4])],
        [vi("y", TensorProto.FLOAT, [1, 4])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 9
    return make_session(model.SerializeToString())


def print_parts(path: str, params, feeds: dict[str, np.ndarray], n_calls: int) -> None:
    """p50 / p99 of each part of one call (:data:`PARTS`), of the recurrence in the scatter layout and of
    an empty ``session.run``."""
    for label, inputs, outputs in PARTS:
        sess = part_session(path, inputs, outputs)
        sub = {k: feeds[k] for k in inputs}
        q50, q99 = percentiles(lambda sess=sess, sub=sub: sess.run(None, sub), n_calls)
        print(f"  part {label:<24}: p50 {q50:.3f} ms  p99 {q99:.3f} ms")
    sess = layout_session(params, "scatter")
    sub = {"h": feeds["h"]}
    q50, q99 = percentiles(lambda: sess.run(None, sub), n_calls)
    print(f"  part {'recurrence, scatter':<24}: p50 {q50:.3f} ms  p99 {q99:.3f} ms")
    sess = run_overhead_session()
    x = {"x": np.zeros((1, 4), np.float32)}
    q50, q99 = percentiles(lambda: sess.run(None, x), n_calls)
    print(f"  part {'session.run (Identity)':<24}: p50 {q50:.3f} ms  p99 {q99:.3f} ms")


def main() -> None:
    path = sys.argv[1] if len(sys.argv) > 1 else str(repo_root() / "models" / "t_graph_init.onnx")
    n_calls = int(sys.argv[2]) if len(sys.argv) > 2 else 2000
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    tg = TGraph(path)
    rng = np.random.default_rng(0)
    p = rng.normal(size=82).astype(np.float32)
    print("machine:", machine())
    print(f"checkpoint: {path} ({tg.checkpoint.file_size:,} bytes)")
    o50, o99 = percentiles(lambda: tg.step(p), n_calls)
    params = tg.checkpoint.params
    state = {"beta": zero_state(params)[0], "h": zero_state(params)[1]}
    p64 = p.astype(np.float64)

    def ref_call() -> None:
        _, state["beta"], state["h"], _ = step(params, p64, None, state["beta"], state["h"])

    r50, r99 = percentiles(ref_call, max(n_calls // 4, 100))
    verdict = "met" if o99 < TARGET_P99_MS else "NOT met"
    print(f"ONNX Runtime float32, 1 thread : p50 {o50:.3f} ms  p99 {o99:.3f} ms  ", end="")
    print(f"(p99 < {TARGET_P99_MS} ms: {verdict})")
    print(f"NumPy float64 reference        : p50 {r50:.3f} ms  p99 {r99:.3f} ms")
    h = np.abs(rng.normal(size=tg.checkpoint.input_shapes["h"])).astype(np.float32)
    feeds = {
        "p": p.reshape(1, -1),
        "depth": rng.normal(size=tg.checkpoint.input_shapes["depth"]).astype(np.float32),
        "beta": rng.normal(size=tg.checkpoint.input_shapes["beta"]).astype(np.float32),
        "h": h,
    }
    edges = tg.metadata.get("edges", {})
    if edges.get("layout") == "ell":
        buckets = edges["ell_buckets"]
        padded = sum(int(c) * int(w) for c, w in buckets)
        print(
            f"recurrence layout ell: {edges['nnz']:,} non-zeros, {padded:,} padded entries, "
            f"{len(buckets)} buckets"
        )
    if tg.metadata.get("core", "ei_graph") != "gru":
        print_parts(path, params, feeds, n_calls)


if __name__ == "__main__":
    main()
