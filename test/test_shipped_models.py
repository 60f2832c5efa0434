"""The shipped models agree with their float64 references within tolerance (fly_g1_policy.model_check)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fly_g1_policy.model_check import R1_TOLERANCE, r1_errors, t_graph_errors, t_graph_tolerance

ROOT = Path(__file__).resolve().parent.parent


def test_shipped_t_graph_matches_its_float64_recurrence() -> None:
    err = t_graph_errors(ROOT / "models" / "t_graph.onnx")
    tol = t_graph_tolerance()
    assert max(err["max_err_h"], err["max_err_a"], err["max_err_beta"], err["max_err_z"]) <= tol, err


def test_shipped_r1_matches_its_float64_actor() -> None:
    err = r1_errors(ROOT / "models" / "r1.onnx")
    assert err["max_err_a"] <= R1_TOLERANCE, err


def test_the_r1_check_detects_a_changed_weight(tmp_path: Path) -> None:
    """A graph whose output is shifted by 1e-3 (an Add the float64 actor does not have) fails the check."""
    import onnx
    from onnx import helper, numpy_helper

    model = onnx.load(str(ROOT / "models" / "r1.onnx"))
    out = model.graph.output[0].name
    shift = numpy_helper.from_array(np.full((1, 29), 1e-3, dtype=np.float32), "fly_g1_test_shift")
    model.graph.initializer.append(shift)
    for node in model.graph.node:
        node.output[:] = [f"{o}_raw" if o == out else o for o in node.output]
    model.graph.node.append(helper.make_node("Add", [f"{out}_raw", "fly_g1_test_shift"], [out]))
    path = tmp_path / "shifted.onnx"
    onnx.save(model, str(path))
    assert r1_errors(path)["max_err_a"] > R1_TOLERANCE
