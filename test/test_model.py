"""The torch module equals the float64 reference and keeps the parametrisation exact."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fly_g1_policy.connectome import build_connectome
from fly_g1_policy.core import Params, init_params, recurrent_input, step, zero_state
from fly_g1_policy.model import TGraphModel, _GraphRecurrence, gru_sequence
from fly_g1_policy.schemas import TrainConfig
from fly_g1_policy.train.settings import core_connectome
from fly_g1_sim.typed_config import load


@pytest.fixture(scope="module")
def params() -> Params:
    return init_params(build_connectome(), seed=3)


def test_torch_float64_matches_numpy_50_steps(params: Params) -> None:
    torch.set_num_threads(1)
    model = TGraphModel.from_params(params, dtype=torch.float64)
    rng = np.random.default_rng(0)
    beta, h = (np.tile(x, (2, 1)) for x in zero_state(params))
    tb, th = model.zero_state(2)
    err = 0.0
    with torch.no_grad():
        for _ in range(50):
            p = rng.normal(size=(2, 82))
            d = rng.normal(scale=0.5, size=(2, 36, 32))
            a, beta, h, z = step(params, p, d, beta, h)
            ta, tb, th, tz = model(torch.from_numpy(p), torch.from_numpy(d), tb, th)
            for ref, got in ((a, ta), (beta, tb), (h, th), (z, tz)):
                err = max(err, float(np.abs(got.numpy() - ref).max()))
    assert err <= 1e-10


def test_params_round_trip_exact(params: Params) -> None:
    back = TGraphModel.from_params(params, dtype=torch.float64).to_params()
    assert back.sha256() == params.sha256()


def test_sign_support_exact_after_update(params: Params) -> None:
    model = TGraphModel(params, dtype=torch.float32)
    p = torch.randn(4, 82)
    tb, th = model.zero_state(4)
    th = torch.rand_like(th)
    a, *_ = model(p, None, tb, th)
    a.square().sum().backward()
    assert model.w_mag.grad is not None and model.theta.grad is not None
    with torch.no_grad():
        model.w_mag -= 1e3 * model.w_mag.grad  # a huge step drives some magnitudes negative
    model.project_()
    prm = model.to_params()
    assert np.all(prm.w_mag >= 0)
    w = prm.w_values()
    nz = w != 0
    assert np.array_equal(np.sign(w[nz]), params.dale[params.src][nz])
    assert np.array_equal(prm.src, params.src) and np.array_equal(prm.dst, params.dst)
    al = model.alpha().detach().numpy()
    assert al.min() > params.alpha_lo and al.max() < params.alpha_hi


def test_recurrent_input_matches_the_numpy_edge_list(params: Params) -> None:
    h = np.random.default_rng(1).random((3, params.n))
    got = TGraphModel(params, dtype=torch.float64).recurrent_input(torch.from_numpy(h)).numpy()
    assert float(np.abs(got - recurrent_input(params, h)).max()) < 1e-12


def test_the_recurrences_backward_passes_gradcheck() -> None:
    """The hand-written backward of the core (state, drive, edge values, alpha) against finite differences,
    float64, on the smoke config's 170-entry core (kinks of the ReLU are not hit by random inputs)."""
    small = init_params(core_connectome(load("train_smoke", TrainConfig)), seed=0)
    model = TGraphModel(small, dtype=torch.float64)
    g = torch.Generator().manual_seed(0)
    n, t_len, b = small.n, 3, 2
    h0 = torch.rand(n, b, generator=g, dtype=torch.float64, requires_grad=True)
    ub = torch.randn(n, t_len, b, generator=g, dtype=torch.float64, requires_grad=True)
    w = model.w_values().detach().requires_grad_(True)
    alpha = model.alpha().detach().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda *x: _GraphRecurrence.apply(*x, model), (h0, ub, w, alpha))


def test_the_gru_sequences_backward_passes_gradcheck() -> None:
    """The hand-written backward of T GRU calls (input halves, state, W_hh, b_hh), float64."""
    g = torch.Generator().manual_seed(0)
    t_len, b, m = 4, 3, 5
    args = [
        torch.randn(t_len, b, 3 * m, generator=g, dtype=torch.float64),
        torch.randn(b, m, generator=g, dtype=torch.float64),
        torch.randn(3 * m, m, generator=g, dtype=torch.float64) * 0.5,
        torch.randn(3 * m, generator=g, dtype=torch.float64),
    ]
    assert torch.autograd.gradcheck(gru_sequence, [x.requires_grad_(True) for x in args])
