"""TGraph: carried state, reset hook, one-call substitutions, counterfactual probes, repeatability."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fly_g1_policy.checkpoint import Checkpoint, export_checkpoint, load_checkpoint
from fly_g1_policy.connectome import build_connectome
from fly_g1_policy.core import init_params, step
from fly_g1_policy.t_graph import TGraph


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory: pytest.TempPathFactory) -> Checkpoint:
    con = build_connectome()
    path = export_checkpoint(init_params(con, seed=0), con, tmp_path_factory.mktemp("tg") / "t.onnx", {})
    return load_checkpoint(path)


def _inputs(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.normal(size=82).astype(np.float32) for _ in range(n)]


def test_state_carried_and_matches_reference(ckpt: Checkpoint) -> None:
    tg = TGraph(ckpt)
    assert not tg.h.any() and not tg.beta.any()
    prm = ckpt.params
    beta, h = np.zeros(256), np.zeros(prm.n)
    for p in _inputs(5):
        a, z = tg.step(p)
        a_ref, beta, h, z_ref = step(prm, p.astype(np.float64), None, beta, h)
        assert np.abs(a - a_ref).max() < 1e-5 and np.abs(z - z_ref).max() < 1e-5
    assert np.abs(tg.h - h).max() < 1e-5 and tg.n_calls == 5
    p = _inputs(1)[0]
    a1, _ = tg.step(p)
    a2, _ = tg.step(p)
    assert np.abs(a1 - a2).max() > 0  # same input, different carried state


def test_reset_and_repeatable(ckpt: Checkpoint) -> None:
    seq = _inputs(4, seed=1)
    tg = TGraph(ckpt)
    first = [tg.step(p)[0] for p in seq]
    tg.reset()
    assert not tg.h.any() and not tg.beta.any() and tg.n_calls == 0
    again = [tg.step(p)[0] for p in seq]
    other = [TGraph(ckpt).step(p)[0] for p in seq[:1]]
    assert all(np.array_equal(x, y) for x, y in zip(first, again, strict=True))
    assert np.array_equal(other[0], first[0])


def test_reset_state_every_call(ckpt: Checkpoint) -> None:
    tg = TGraph(ckpt, reset_state_every_call=True)
    seq = _inputs(3, seed=2)
    for p in seq:
        beta = tg.beta
        a, _ = tg.step(p)
        a_ref = ckpt.run(p, None, beta, np.zeros(ckpt.params.n))[0][0]
        assert np.array_equal(a, a_ref)
    assert tg.beta.any()  # beta is still carried


def test_substitution_consumed_after_one_call(ckpt: Checkpoint) -> None:
    seq = _inputs(3, seed=3)
    tg, ref = TGraph(ckpt), TGraph(ckpt)
    tg.step(seq[0])
    ref.step(seq[0])
    h_sub = np.full(ckpt.params.n, 0.3, np.float32)
    tg.substitute(h=h_sub)
    assert tg.pending == ("h",)
    a, _ = tg.step(seq[1])
    carried = ckpt.run(seq[1], None, ref.beta, h_sub)
    assert np.array_equal(a, carried[0][0])
    assert tg.pending == ()
    # the next call uses the carried state again (which came from the substituted call)
    a_next, _ = tg.step(seq[2])
    assert np.array_equal(a_next, ckpt.run(seq[2], None, carried[1], carried[2])[0][0])


def test_substitution_argument_depth_and_p(ckpt: Checkpoint) -> None:
    p = _inputs(1, seed=4)[0]
    d = np.full((36, 32), 0.5, np.float32)
    tg = TGraph(ckpt)
    a, z = tg.step(p, substitute={"depth": d, "p": np.zeros(82)})
    expect = ckpt.run(np.zeros(82), d, np.zeros(256), np.zeros(ckpt.params.n))
    assert np.array_equal(a, expect[0][0]) and np.array_equal(z, expect[3][0])
    assert tg.pending == ()


def test_counterfactual_leaves_state_unchanged(ckpt: Checkpoint) -> None:
    seq = _inputs(3, seed=5)
    tg = TGraph(ckpt)
    tg.step(seq[0])
    h0, b0, n0 = tg.h, tg.beta, tg.n_calls
    probe = tg.counterfactual(seq[1])
    zero_h = tg.counterfactual(seq[1], h=np.zeros(ckpt.params.n))
    deep = tg.counterfactual(seq[1], depth=np.full((36, 32), -0.5), beta=np.zeros(256))
    assert np.array_equal(tg.h, h0) and np.array_equal(tg.beta, b0) and tg.n_calls == n0
    assert probe.a.shape == (15,) and deep.z.shape == (128,) and zero_h.h_next.shape == (ckpt.params.n,)
    a, z = tg.step(seq[1])
    assert np.array_equal(a, probe.a) and np.array_equal(z, probe.z)


def test_accepts_path(ckpt: Checkpoint) -> None:
    tg = TGraph(Path(ckpt.path))
    assert tg.metadata["core"] == "ei_graph"
