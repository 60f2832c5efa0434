"""ONNX checkpoint: round trip, metadata, errors, float64-vs-ORT agreement, component counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from fly_g1_policy.checkpoint import (
    Checkpoint,
    CheckpointError,
    component_counts,
    export_checkpoint,
    format_component_counts,
    load_checkpoint,
    numerical_check,
)
from fly_g1_policy.connectome import Connectome, build_connectome
from fly_g1_policy.core import Params, init_params
from fly_g1_sim.typed_config import load, replace

INTERFACE = {
    "action_scale": 0.25,
    "action_clip": [-20, 20],
    "obs_layout": [["gravity", 3]],
    "hold": [0.0] * 14,
}


@pytest.fixture(scope="module")
def con() -> Connectome:
    return build_connectome()


@pytest.fixture(scope="module")
def params(con: Connectome) -> Params:
    return init_params(con, seed=0)


@pytest.fixture(scope="module")
def path(tmp_path_factory: pytest.TempPathFactory, params: Params, con: Connectome) -> Path:
    return export_checkpoint(params, con, tmp_path_factory.mktemp("ck") / "t.onnx", INTERFACE)


@pytest.fixture(scope="module")
def ckpt(path: Path) -> Checkpoint:
    return load_checkpoint(path)


def test_round_trip_params(ckpt: Checkpoint, params: Params) -> None:
    rec = ckpt.params
    assert np.array_equal(rec.src, params.src) and np.array_equal(rec.dst, params.dst)
    assert np.array_equal(rec.dale, params.dale) and np.array_equal(rec.mn_idx, params.mn_idx)
    for name in ("w_mag", "P", "B", "b", "theta", "C", "W_hh", "Q", "b_z"):
        np.testing.assert_array_equal(getattr(rec, name), getattr(params, name).astype(np.float32))
    assert (rec.alpha_lo, rec.alpha_hi) == (params.alpha_lo, params.alpha_hi)


def test_metadata(ckpt: Checkpoint, params: Params, con: Connectome) -> None:
    m = ckpt.metadata
    assert m["core"] == "ei_graph"
    assert m["interface"] == INTERFACE
    assert m["alpha_range"] == [0.1, 0.8]
    assert m["mn_indices"] == con.mn_indices.tolist()
    assert m["labels"]["class_names"] == ["DN", "IN", "MN"] and len(m["labels"]["group_names"]) == 37
    assert len(m["labels"]["class_of_entry"]) == 3609 and len(m["soma"]["xyz"]) == 3 * 3609
    assert m["edges"]["nnz"] == 101263 and m["edges"]["support_sha256"] == con.edge_hash()
    prov = m["provenance"]
    assert prov["source"] == "synthetic" and prov["params_sha256"] == params.sha256()
    assert prov["seed"] == con.provenance["seed"] and prov["config_hash"] == con.provenance["config_hash"]
    assert m["signs"]["annotation"].count("0") == 86


def test_size_and_no_dense_w(path: Path) -> None:
    assert path.stat().st_size < 6_000_000
    model = onnx.load(str(path))
    assert max(int(np.prod(t.dims)) for t in model.graph.initializer) < 3609 * 3609 // 10


def test_float64_vs_onnxruntime(ckpt: Checkpoint, params: Params) -> None:
    tol = load("core").numerical_check.tolerance
    for prm in (None, params):
        err = numerical_check(ckpt, params=prm)
        assert err["max_err_h"] <= tol and err["max_err_a"] <= tol
        assert err["max_err_beta"] <= tol and err["max_err_z"] <= tol


def test_scatter_layout(tmp_path: Path, params: Params, con: Connectome) -> None:
    cfg = load("core")
    cfg = replace(cfg, onnx=replace(cfg.onnx, sparse_layout="scatter"))
    ck = load_checkpoint(export_checkpoint(params, con, tmp_path / "s.onnx", {}, cfg=cfg))
    assert ck.metadata["edges"]["layout"] == "scatter"
    assert np.array_equal(ck.params.src, params.src)
    assert numerical_check(ck, n_calls=3)["max_err_h"] <= 1e-5


def test_component_counts(ckpt: Checkpoint) -> None:
    c = component_counts(ckpt)
    expect = {"states": 3609, "nnz_W": 101263, "diagonal_W": 2, "nnz_B": 230976, "size_P": 13440,
              "size_C": 2025, "readout_states": 135, "actuators_policy": 15, "actuators_held": 14,
              "actuators_total": 29}  # fmt: skip
    assert {k: c[k] for k in expect} == expect
    text = format_component_counts(c)
    assert "101,263" in text and "230,976" in text


def test_error_missing_file(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match=r"not found.*nope.onnx"):
        load_checkpoint(tmp_path / "nope.onnx")


def test_error_not_onnx(tmp_path: Path) -> None:
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"this is not a protobuf \xff\xfe" * 10)
    with pytest.raises(CheckpointError, match=r"bad.onnx"):
        load_checkpoint(bad)
    truncated = tmp_path / "truncated.onnx"
    truncated.write_bytes(b"")
    with pytest.raises(CheckpointError, match=r"truncated.onnx"):
        load_checkpoint(truncated)


def test_error_missing_io(tmp_path: Path) -> None:
    x = helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 2])
    y = helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 2])
    g = helper.make_graph([helper.make_node("Relu", ["x"], ["y"])], "g", [x], [y])
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 21)])
    m.ir_version = 10
    other = tmp_path / "other.onnx"
    onnx.save(m, str(other))
    with pytest.raises(CheckpointError, match=r"other.onnx.*inputs"):
        load_checkpoint(other)


def test_error_missing_metadata(tmp_path: Path, path: Path) -> None:
    m = onnx.load(str(path))
    keep = [p for p in m.metadata_props if p.key != "provenance"]
    del m.metadata_props[:]
    m.metadata_props.extend(keep)
    stripped = tmp_path / "stripped.onnx"
    onnx.save(m, str(stripped))
    with pytest.raises(CheckpointError, match=r"stripped.onnx.*provenance"):
        load_checkpoint(stripped)


def test_interface_must_be_json(tmp_path: Path, params: Params, con: Connectome) -> None:
    with pytest.raises(CheckpointError, match="JSON"):
        export_checkpoint(params, con, tmp_path / "x.onnx", {"bad": object()})
