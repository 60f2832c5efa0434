"""Numerical checks of the shipped models against their float64 references.

* T_graph (``models/t_graph.onnx``): :func:`fly_g1_policy.checkpoint.numerical_check`, the float64 NumPy
  recurrence vs ONNX Runtime float32 over a recorded rollout (config/core.yaml ``numerical_check``); max
  |error| of the hidden state h, the raw action a, beta and z.
* R1 (``models/r1.onnx``): the exported actor's tensors loaded into the torch actor
  (:class:`fly_g1_policy.rl.networks.WalkerActor`, or the residual on one that the provenance's config
  names: :func:`fly_g1_policy.rl.residual.build_actor`) run in float64, vs ONNX Runtime float32 on
  ``R1_SAMPLES`` inputs: walker entries drawn around the checkpoint's normaliser (mean + std N(0, 1)),
  height-scan entries N(0, 0.1 m); max |error| of the 29 raw actions.

``python scripts/check_models.py`` prints both, with the commit, for the documentation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

R1_SAMPLES = 256
R1_SEED = 3
R1_TOLERANCE = 1.0e-5
"""Max |raw action error| of R1's float32 graph vs float64 (actions are O(1); float32 keeps ~1e-7 of it
per layer)."""


def t_graph_errors(path: str | Path) -> dict[str, float]:
    """Max |float32 ONNX - float64 reference| per output of the T_graph checkpoint at ``path``."""
    from fly_g1_policy.checkpoint import load_checkpoint, numerical_check

    return numerical_check(load_checkpoint(path))


def t_graph_tolerance() -> float:
    """The checkpoint tolerance of config/core.yaml ``numerical_check``."""
    from fly_g1_sim.typed_config import load

    return float(load("core").numerical_check.tolerance)


def r1_errors(path: str | Path, samples: int = R1_SAMPLES, seed: int = R1_SEED) -> dict[str, float]:
    """Max |float32 ONNX - float64 torch| of the raw actions of the R1 checkpoint at ``path``."""
    import json

    import onnx
    import torch
    from onnx import numpy_helper

    from fly_g1_policy.height_scan import HeightScan
    from fly_g1_policy.reference import onnx_session
    from fly_g1_policy.rl.networks import WALKER_INPUTS, WalkerActor
    from fly_g1_policy.rl.residual import build_actor
    from fly_g1_policy.schemas import RLResidual
    from fly_g1_sim.typed_config import build

    model = onnx.load(str(path))
    arrays = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
    meta = {p.key: p.value for p in model.metadata_props}
    cfg = json.loads(meta.get("provenance", "{}")).get("config", {})
    (inp,) = model.graph.input
    n_in = int(inp.type.tensor_type.shape.dim[1].dim_value)
    base = WalkerActor(n_in - WALKER_INPUTS)
    spec = cfg.get("residual")
    residual = None if spec is None else build(RLResidual, spec, f"{path}: provenance config", "residual")
    actor = build_actor(residual, HeightScan(), base)
    state = actor.state_dict()
    actor.load_state_dict({k: torch.tensor(np.array(arrays[k])) for k in state})
    actor = actor.double().eval()
    rng = np.random.default_rng(seed)
    prefix = "" if actor is base else "base."
    mean = np.asarray(arrays[prefix + "obs_mean"], dtype=np.float64)
    std = np.asarray(arrays[prefix + "obs_std"], dtype=np.float64)
    walker = mean + std * rng.normal(size=(samples, WALKER_INPUTS))
    scan = rng.normal(0.0, 0.1, size=(samples, n_in - WALKER_INPUTS))
    x = np.concatenate([walker, scan], axis=1).astype(np.float32)  # the graph's input precision
    session = onnx_session(path, threads=1)
    name = session.get_inputs()[0].name
    got = np.concatenate([session.run(None, {name: x[i : i + 1]})[0] for i in range(samples)])
    with torch.no_grad():
        ref = actor(torch.from_numpy(x.astype(np.float64))).numpy()
    return {"max_err_a": float(np.abs(got.astype(np.float64) - ref).max()), "samples": float(samples)}
