"""Resource-matched control cores keep what they promise to keep, and run through the T_graph chain."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from fly_g1_policy.checkpoint import export_checkpoint, load_checkpoint
from fly_g1_policy.connectome import CLASS_ORDER, ConnectomeError, build_connectome, class_counts
from fly_g1_policy.controls import make_control
from fly_g1_policy.core import init_params, step, zero_state
from fly_g1_policy.model import TGraphModel
from fly_g1_sim.interface import interface_metadata


@pytest.fixture(scope="module")
def con():
    return build_connectome()


def _keys(c) -> np.ndarray:
    return c.src * c.n + c.dst


def _sign_blocks(c) -> dict[tuple[str, int, str], int]:
    return {(a, s, b): int(np.sum((c.cls[c.src] == a) & (c.sign[c.src] == s) & (c.cls[c.dst] == b)))
            for a in CLASS_ORDER for s in (-1, 0, 1) for b in CLASS_ORDER}  # fmt: skip


def test_random_ei_keeps_the_block_and_sign_counts_and_draws_new_edges(con) -> None:
    r = make_control(con, "random_ei", seed=1)
    assert r.nnz == con.nnz and np.array_equal(class_counts(r), class_counts(con))
    assert _sign_blocks(r) == _sign_blocks(con)
    assert np.array_equal(np.sort(r.weight), np.sort(con.weight))
    assert np.sum(r.src == r.dst) == np.sum(con.src == con.dst)
    assert np.intersect1d(_keys(r), _keys(con)).size < 0.05 * con.nnz


def test_rewire_keeps_every_degree_and_sign_and_moves_the_targets(con) -> None:
    r = make_control(con, "rewired", seed=1)
    for a, b in ((r.src, con.src), (r.dst, con.dst)):
        assert np.array_equal(np.bincount(a, minlength=con.n), np.bincount(b, minlength=con.n))
    assert np.array_equal(r.sign, con.sign)
    assert np.sum(r.src == r.dst) <= np.sum(con.src == con.dst)
    assert np.intersect1d(_keys(r), _keys(con)).size < 0.1 * con.nnz


def test_subsample_keeps_a_fraction_of_each_class_and_only_edges_among_them(con) -> None:
    s = make_control(con, "subsampled", seed=0, fraction=0.25)
    for c in CLASS_ORDER:
        assert np.sum(s.cls == c) == round(0.25 * np.sum(con.cls == c))
    old = {int(i): k for k, i in enumerate(con.ids)}
    back = np.array([old[int(i)] for i in s.ids])
    assert np.all(np.isin(back[s.src] * con.n + back[s.dst], _keys(con)))


def test_a_control_with_the_same_seed_is_the_same_graph(con) -> None:
    a, b = make_control(con, "rewired", seed=3), make_control(con, "rewired", seed=3)
    assert np.array_equal(_keys(a), _keys(b))
    with pytest.raises(ConnectomeError, match="known"):
        make_control(con, "dense_gru")


@pytest.mark.parametrize("name", ["no_recurrence", "random_ei"])
def test_a_control_core_exports_and_matches_its_float64_reference(con, name: str, tmp_path: Path) -> None:
    c = make_control(con, name, seed=0)
    params = init_params(c, seed=0)
    path = export_checkpoint(params, c, tmp_path / "c.onnx", dict(interface_metadata()))
    ck = load_checkpoint(path)
    rng = np.random.default_rng(0)
    p, h = rng.normal(size=82), rng.uniform(0.0, 0.3, params.n)
    beta = zero_state(params)[0]
    a, _, h_next, _ = step(params, p, None, beta, h)
    got = ck.run(p, None, beta, h)
    assert np.abs(got[0] - a).max() < 1e-5 and np.abs(got[2] - h_next).max() < 1e-5
    assert ck.params.nnz == c.nnz
    if name == "no_recurrence":
        model = TGraphModel(params)
        assert torch.count_nonzero(model.recurrent_input(torch.ones(2, params.n))) == 0


@pytest.mark.slow
def test_a_control_arm_distils_and_exports_its_own_support(tmp_path: Path) -> None:
    import yaml

    from fly_g1_policy.train.run import Trainer

    variant = tmp_path / "arm.yaml"
    variant.write_text(yaml.safe_dump({"base": "train_smoke", "iterations": 1,
                                       "control": {"name": "rewired", "seed": 2}}))  # fmt: skip
    trainer = Trainer(str(variant), tmp_path / "run")
    trainer.train(progress=False)
    ck = load_checkpoint(trainer.export(tmp_path / "arm.onnx"))
    assert ck.metadata["provenance"]["control"] == "rewired"
    assert ck.params.nnz == trainer.connectome.nnz
    assert np.array_equal(ck.params.src, trainer.connectome.src)
