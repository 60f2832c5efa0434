"""The dense-GRU control arm (issue 22): parameter matching, the NumPy / torch / ONNX forms agree, the
checkpoint runs where a T_graph one runs, it trains, and the config digest of the graph arm is kept."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import numpy as np
import pytest
import torch

from fly_g1_policy.checkpoint import (
    Checkpoint,
    CheckpointError,
    component_counts,
    export_checkpoint,
    load_checkpoint,
    numerical_check,
)
from fly_g1_policy.core import init_params
from fly_g1_policy.cores import CORE_KINDS, core_kind, kind_of
from fly_g1_policy.gru_core import (
    SHARED_FIELDS,
    GRUParams,
    connectome_core_parameter_count,
    gru_core_parameter_count,
    init_gru_params,
    matched_counts,
    matched_hidden,
    step,
    zero_state,
)
from fly_g1_policy.model import GRUCoreModel
from fly_g1_policy.schemas import TrainConfig
from fly_g1_policy.train.settings import config_digest, core_connectome
from fly_g1_sim.typed_config import load, replace, to_dict

SMOKE = "train_smoke"


@pytest.fixture(scope="module")
def con():
    return core_connectome(load(SMOKE))


@pytest.fixture(scope="module")
def params(con) -> GRUParams:
    return init_gru_params(con, seed=0)


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory: pytest.TempPathFactory, params: GRUParams, con) -> Checkpoint:
    return load_checkpoint(export_checkpoint(params, con, tmp_path_factory.mktemp("gru") / "g.onnx", {}))


def _inputs(n: int, h: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 82)), rng.normal(0.0, 0.3, (n, 256)), rng.normal(0.0, 0.3, (n, h))


def test_the_shipped_connectome_matches_341497_parameters_with_304_units() -> None:
    from fly_g1_policy.connectome import build_connectome

    counts = matched_counts(build_connectome())
    assert counts == {"hidden": 304, "gru_core": 342_015, "graph_core": 341_497}


def test_the_gru_count_is_within_one_hidden_step_of_the_graph_count(con, params: GRUParams) -> None:
    target = connectome_core_parameter_count(con)
    assert params.core_parameter_count() == gru_core_parameter_count(params.n, 64, 15)
    below, above = (gru_core_parameter_count(params.n + d, 64, 15) for d in (-1, 1))
    assert abs(params.core_parameter_count() - target) <= min(abs(below - target), abs(above - target))
    assert below <= target <= above
    assert matched_hidden(gru_core_parameter_count(40, 64, 15), 64, 15) == 40


def test_the_shared_arrays_are_the_graph_arms_initialisation(con, params: GRUParams) -> None:
    graph = init_params(con, seed=0)
    for name in SHARED_FIELDS:
        np.testing.assert_array_equal(getattr(params, name), getattr(graph, name), err_msg=name)
    k = 1.0 / np.sqrt(params.n)
    assert np.abs(params.Wc_hh).max() <= k and params.C.shape == (15, params.n)


def test_numpy_and_torch_agree_in_float64(params: GRUParams) -> None:
    p, beta, h = _inputs(3, params.n)
    ref = step(params, p, None, beta, h)
    model = GRUCoreModel.from_params(params, dtype=torch.float64)
    got = model(torch.from_numpy(p), None, torch.from_numpy(beta), torch.from_numpy(h))
    for r, g in zip(ref, got, strict=True):
        np.testing.assert_allclose(g.detach().numpy(), r, rtol=0, atol=1e-12)


def test_to_params_round_trips(params: GRUParams) -> None:
    back = GRUCoreModel.from_params(params, dtype=torch.float64).to_params()
    assert back.sha256() == params.sha256()


def test_onnx_matches_the_float64_core_within_the_tolerance(ckpt: Checkpoint) -> None:
    errors = numerical_check(ckpt)
    assert (
        max(v for k, v in errors.items() if k.startswith("max_err")) <= load("core").numerical_check.tolerance
    )


def test_export_and_load_round_trip(ckpt: Checkpoint, params: GRUParams) -> None:
    assert isinstance(ckpt.params, GRUParams) and kind_of(ckpt.params) is core_kind("gru")
    for name in ("Wc_ih", "Wc_hh", "C", "P", "W_hh"):
        np.testing.assert_array_equal(getattr(ckpt.params, name), getattr(params, name).astype(np.float32))
    meta = ckpt.metadata
    assert meta["core"] == "gru" and ckpt.input_shapes["h"] == [1, params.n]
    assert meta["parameters"]["gru_core"] == params.core_parameter_count()
    assert meta["parameters"]["graph_core"] == connectome_core_parameter_count(core_connectome(load(SMOKE)))
    assert component_counts(ckpt)["core_parameters"] == params.core_parameter_count()


def test_a_gru_of_another_size_than_the_matched_one_is_refused(
    con, params: GRUParams, tmp_path: Path
) -> None:
    other = init_gru_params(con, seed=0, hidden=params.n + 1)
    with pytest.raises(CheckpointError, match="not the one matched"):
        export_checkpoint(other, con, tmp_path / "x.onnx", {})


def test_tgraph_runs_a_gru_checkpoint_as_the_float64_core(ckpt: Checkpoint) -> None:
    from fly_g1_policy.t_graph import TGraph

    prm = ckpt.params
    tg = TGraph(ckpt)
    beta, h = zero_state(prm)
    for p in _inputs(4, prm.n)[0]:
        a, z = tg.step(p)
        a_ref, beta, h, z_ref = step(prm, p, None, beta, h)
        assert np.abs(a - a_ref).max() < 1e-5 and np.abs(z - z_ref).max() < 1e-5
    assert tg.h.shape == (prm.n,) and np.abs(tg.h - h).max() < 1e-5


def test_the_motor_state_reset_zeroes_h_before_every_call(ckpt: Checkpoint) -> None:
    from fly_g1_policy.t_graph import TGraph

    prm = ckpt.params
    p = _inputs(1, prm.n)[0][0]
    tg = TGraph(ckpt, reset_state_every_call=True)
    tg.step(p)
    a, _ = tg.step(p)
    beta1 = step(prm, p, None, *zero_state(prm))[1]
    assert not tg.last_inputs["h"].any() and tg.h.any()
    assert np.abs(a - step(prm, p, None, beta1, np.zeros(prm.n))[0]).max() < 1e-5


def test_one_call_substitutions_and_the_probe_act_on_a_gru_checkpoint(ckpt: Checkpoint) -> None:
    from fly_g1_policy.intervention import KINDS, substitution
    from fly_g1_policy.intervention_probe import ProbeInputs, probe
    from fly_g1_policy.t_graph import TGraph

    prm = ckpt.params
    tg = TGraph(ckpt)
    ps = _inputs(3, prm.n)[0]
    tg.step(ps[0])
    expected = tg.counterfactual(ps[1], h=np.zeros(prm.n)).a
    a, _ = tg.step(ps[1], substitute=substitution("zero_motor_state", ckpt.input_shapes, 0.5))
    np.testing.assert_array_equal(a, expected)
    assert not tg.last_inputs["h"].any() and not tg.pending
    tg.step(ps[2])
    assert tg.last_inputs["h"].any()
    deltas = probe(tg, ProbeInputs.last_call(tg), 0.5)
    assert list(deltas) == list(KINDS) and deltas["zero_motor_state"] > 0.0


def test_the_controller_and_its_labels_take_a_gru_checkpoint(ckpt: Checkpoint) -> None:
    from fly_g1_policy.controllers import make_controller

    ctl = make_controller("t_graph", str(ckpt.path), reset_state_every_call=True)
    assert ctl.labels.class_names == ("GRU",) and ctl.labels.group_names == ("GRU",)
    h = np.arange(ckpt.params.n, dtype=np.float64)
    assert ctl.labels.class_means(h).tolist() == [h.mean()] and ctl.labels.group_means(h).shape == (1,)


def test_the_rollout_controller_runs_the_numpy_gru(params: GRUParams) -> None:
    from fly_g1_policy.train.student import CoreController

    ctl = CoreController(params)
    p = _inputs(1, params.n)[0][0]
    assert ctl.h.shape == (params.n,)
    np.testing.assert_array_equal(ctl.raw_action(p), step(params, p, None, *zero_state(params))[0])


def test_averaging_gru_checkpoints_is_the_mean_and_mixed_kinds_are_refused(ckpt: Checkpoint, con) -> None:
    from fly_g1_policy.train.average import average_params

    q = dataclasses.replace(ckpt.params, C=ckpt.params.C + 1.0)
    avg = average_params([ckpt.params, q])
    np.testing.assert_allclose(avg.C, ckpt.params.C + 0.5)
    with pytest.raises(CheckpointError, match="another core kind"):
        average_params([ckpt.params, init_params(con, seed=0)])


def test_core_kind_names_are_the_registry(tmp_path: Path) -> None:
    field = {f.name: f for f in dataclasses.fields(TrainConfig)}["core_kind"]
    assert set(typing.get_args(typing.get_type_hints(TrainConfig)["core_kind"])) == set(CORE_KINDS)
    assert field.default == "ei_graph"
    with pytest.raises(ValueError, match="unknown core kind"):
        core_kind("lstm")


def _old_digest(cfg: TrainConfig) -> str:
    """The digest rule of a config without the core_kind key."""
    from fly_g1_policy.train.run import RESUMABLE_KEYS

    return config_digest({k: v for k, v in to_dict(cfg).items() if k not in RESUMABLE_KEYS})


def test_the_config_digest_ignores_core_kind_at_its_default() -> None:
    from fly_g1_policy.schemas import _TRAIN_FILES
    from fly_g1_policy.train.run import _digest

    for name in _TRAIN_FILES:
        cfg = load(name, TrainConfig)
        assert "core_kind" not in to_dict(cfg), name
        assert _digest(cfg) == _old_digest(cfg), name
        assert _digest(replace(cfg, core_kind="ei_graph")) == _digest(cfg), name
        assert _digest(replace(cfg, core_kind="gru")) != _digest(cfg), name


@pytest.mark.slow
def test_a_gru_arm_distils_and_exports_a_gru_checkpoint(tmp_path: Path) -> None:
    import yaml

    from fly_g1_policy.t_graph import TGraph
    from fly_g1_policy.train.run import Trainer

    variant = tmp_path / "gru.yaml"
    variant.write_text(yaml.safe_dump({"base": SMOKE, "iterations": 1, "workers": 0, "core_kind": "gru",
                                       "learner": {"passes": 1}}))  # fmt: skip
    trainer = Trainer(str(variant), tmp_path / "run")
    before = trainer.model.to_params()
    trainer.train(progress=False)
    after = trainer.model.to_params()
    assert isinstance(after, GRUParams) and not np.array_equal(after.Wc_hh, before.Wc_hh)
    ck = load_checkpoint(trainer.export(tmp_path / "gru.onnx", "last"))
    assert (
        ck.metadata["core"] == "gru" and ck.metadata["provenance"]["training"]["config"]["core_kind"] == "gru"
    )
    np.testing.assert_array_equal(ck.params.Wc_ih, after.Wc_ih.astype(np.float32))
    assert TGraph(ck).step(np.zeros(82))[0].shape == (15,)
    assert Trainer(str(variant), tmp_path / "run").resumed


@pytest.mark.parametrize("intervention", ["intact", "reset"])
def test_the_headless_study_plays_a_gru_checkpoint(ckpt: Checkpoint, intervention: str) -> None:
    from fly_g1_study.headless import ensure_worker, play_planned
    from fly_g1_study.protocol import PlannedRun

    ensure_worker({"t_graph": str(ckpt.path)})
    played = play_planned(PlannedRun("gru", "t_graph", intervention, "flat", 0.5, 0.0, 5), 0.5)
    steps = played.row["steps"]
    assert steps > 0 and played.arrays["class_means"].shape == (steps, 1)
    assert played.arrays["group_means"].shape == (steps, 1) and played.arrays["z"].shape == (steps, 128)
    assert len(played.probes) == len(range(0, steps, 5)) and len(played.probes[0]["delta"]) == 6
