"""Average T_graph checkpoints of one run into one (weight averaging over snapshots).

Every trainable array (projection, core weight magnitudes, time-constant parameters, readout, depth
encoder, upstream GRU, descending map) is the mean of the inputs'; the recurrent support, the Dale signs,
the readout indices and the alpha bounds must be the same in every input and are kept, so the average is a
valid T_graph (magnitudes of one sign average to the same sign). The metadata is the first input's, with
the provenance naming every input by file name and sha256. GRU-arm checkpoints (metadata ``core: gru``)
average every array (inputs of one hidden size); a mix of core kinds is refused.

Usage: ``python -m fly_g1_policy.train.average --out avg.onnx runs/x/snapshots/it_0040.onnx ...``; rank
the result with the others by ``python -m fly_g1_policy.rl.select --controller t_graph``.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import onnx

from fly_g1_policy import gru_checkpoint
from fly_g1_policy.checkpoint import FLOAT_FIELDS, CheckpointError, build_model, load_checkpoint
from fly_g1_policy.core import Params
from fly_g1_policy.gru_core import ARRAY_FIELDS as GRU_FIELDS
from fly_g1_policy.gru_core import GRUParams
from fly_g1_sim.typed_config import load

FIXED_FIELDS = ("src", "dst", "dale", "mn_idx")
"""What every input must share exactly (the support, the signs and the readout)."""


def average_params(params: list[Params] | list[GRUParams]) -> Params | GRUParams:
    """The mean of ``params`` over :data:`FLOAT_FIELDS` and the edge magnitudes; :data:`FIXED_FIELDS` and
    the alpha bounds must agree (CheckpointError otherwise). GRUParams: the mean of every array (one core
    kind and one hidden size in all inputs)."""
    if not params:
        raise CheckpointError("nothing to average")
    first = params[0]
    for k, p in enumerate(params[1:], start=1):
        if type(p) is not type(first):
            raise CheckpointError(f"input {k} has another core kind than input 0")
    if isinstance(first, GRUParams):
        for k, p in enumerate(params[1:], start=1):
            if p.n != first.n:
                raise CheckpointError(f"input {k} has {p.n} GRU units, input 0 {first.n}")
        return dataclasses.replace(first, **{f: np.mean([getattr(p, f) for p in params], axis=0)
                                             for f in GRU_FIELDS})  # fmt: skip
    for k, p in enumerate(params[1:], start=1):
        for f in FIXED_FIELDS:
            if not np.array_equal(getattr(p, f), getattr(first, f)):
                raise CheckpointError(f"input {k} has another {f} than input 0: not the same core")
        if (p.alpha_lo, p.alpha_hi) != (first.alpha_lo, first.alpha_hi):
            raise CheckpointError(f"input {k} has other alpha bounds than input 0")
    fields = {f: np.mean([getattr(p, f) for p in params], axis=0) for f in (*FLOAT_FIELDS, "w_mag")}
    return dataclasses.replace(first, **fields)


def average_checkpoints(paths: list[Path], out: Path) -> Path:
    """Write the average of the checkpoints at ``paths`` to ``out`` (ONNX) and return it."""
    cks = [load_checkpoint(p) for p in paths]
    avg = average_params([c.params for c in cks])
    meta = copy.deepcopy(cks[0].metadata)
    if isinstance(avg, GRUParams):
        sources = [{"file": c.path.name, "sha256": c.sha256} for c in cks]
        prov = {**meta.get("provenance", {}), "params_sha256": avg.sha256(), "averaged_from": sources}
        meta["provenance"] = prov
        return _save(gru_checkpoint.build_model(avg, meta, load("core")), out)
    w32 = avg.w_values().astype(np.float32)
    meta["edges"] = {k: v for k, v in meta["edges"].items() if not k.startswith("ell_") and k != "layout"}
    meta["edges"]["values_float32_sha256"] = hashlib.sha256(w32.tobytes()).hexdigest()
    prov = dict(meta.get("provenance", {}))
    prov["params_sha256"] = avg.sha256()
    prov["averaged_from"] = [{"file": c.path.name, "sha256": c.sha256} for c in cks]
    meta["provenance"] = prov
    return _save(build_model(avg, meta, load("core")), out)


def _save(model: onnx.ModelProto, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(model, str(out))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m fly_g1_policy.train.average", description=__doc__.splitlines()[0]
    )
    ap.add_argument("inputs", nargs="+", type=Path, help="T_graph ONNX checkpoints of one run")
    ap.add_argument("--out", type=Path, required=True, help="where to write the averaged checkpoint")
    args = ap.parse_args(argv)
    try:
        out = average_checkpoints(list(args.inputs), args.out)
    except CheckpointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    names = json.dumps([p.name for p in args.inputs])
    print(f"{out}: the average of {len(args.inputs)} checkpoints {names}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
