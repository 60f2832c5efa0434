"""Latency of one T_graph policy call: ONNX Runtime (float32, one thread) next to the float64 NumPy reference.

Run: ``python benchmarks/bench_policy.py [checkpoint.onnx] [n_calls]`` (default ``models/t_graph_init.onnx``,
2000 calls). Prints the machine, p50/p99 latency in ms, and whether the 0.5 ms p99 target is met.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without install

from fly_g1_policy.core import step, zero_state
from fly_g1_policy.t_graph import TGraph
from fly_g1_sim.config import repo_root

TARGET_P99_MS = 0.5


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


if __name__ == "__main__":
    main()
