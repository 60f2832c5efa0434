"""Build the synthetic connectome, initialise a T_graph controller and write ``models/t_graph_init.onnx``.

Prints the recurrent-gain check, the component counts read back from the file and the float64-vs-ONNX
numerical check. The robot interface metadata comes from ``fly_g1_sim.interface.interface_metadata()``
when that function exists; otherwise the placeholder ``{}`` is written.

Run: ``python scripts/make_init_checkpoint.py`` (seed from ``config/core.yaml`` ``init.seed``).
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without install

from fly_g1_policy.checkpoint import (
    component_counts,
    export_checkpoint,
    format_component_counts,
    load_checkpoint,
    numerical_check,
)
from fly_g1_policy.connectome import build_connectome, class_counts
from fly_g1_policy.core import gain_report, init_params
from fly_g1_sim.config import repo_root
from fly_g1_sim.typed_config import load


def robot_interface_metadata() -> dict[str, Any]:
    """The robot-side interface mapping if the simulator provides one, else ``{}``."""
    try:
        mod = importlib.import_module("fly_g1_sim.interface")
        fn = getattr(mod, "interface_metadata", None)
        if callable(fn):
            return dict(fn())
        print("fly_g1_sim.interface has no interface_metadata(); writing {}")
        return {}
    except Exception as exc:  # the body side may not exist yet
        print(f"interface metadata unavailable ({type(exc).__name__}: {exc}); writing {{}}")
        return {}


def main() -> None:
    core_cfg = load("core")
    connectome = build_connectome()
    print(f"connectome: n={connectome.n} nnz={connectome.nnz} source={connectome.provenance['source']}")
    print("class counts N_ab (DN, IN, MN):\n", class_counts(connectome))
    params = init_params(connectome, cfg=core_cfg)
    g = core_cfg.gain_check
    report = gain_report(params, int(g.n_calls), int(g.seed), float(g.p_std))
    print("recurrent gain check:", json.dumps(report, indent=1))
    out = repo_root() / "models" / "t_graph_init.onnx"
    export_checkpoint(
        params,
        connectome,
        out,
        robot_interface_metadata(),
        cfg=core_cfg,
        provenance={"init_seed": int(core_cfg.init.seed), "kind": "initialisation (untrained)"},
    )
    ckpt = load_checkpoint(out)
    print(f"wrote {out} ({ckpt.file_size:,} bytes, sha256 {ckpt.sha256[:16]}...)")
    print("component counts:\n" + format_component_counts(component_counts(ckpt)))
    errs = numerical_check(ckpt, params=params)
    print("numerical check (float64 reference vs ONNX Runtime float32):", json.dumps(errs))


if __name__ == "__main__":
    main()
