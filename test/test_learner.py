"""The learning step: the sequence path's loss and gradients equal a per-call dense autograd reference of
the core's equations, and dropping ended episodes from a chunk changes no update."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fly_g1_policy.core import init_params
from fly_g1_policy.gru_core import init_gru_params
from fly_g1_policy.model import GRUCoreModel, TGraphModel
from fly_g1_policy.schemas import TrainConfig
from fly_g1_policy.train.learner import make_batch, tbptt_update
from fly_g1_policy.train.settings import core_connectome
from fly_g1_sim.typed_config import load


@pytest.fixture(scope="module")
def con():
    return core_connectome(load("train_smoke", TrainConfig))


def _episodes(lengths: list[int], seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.normal(0, 0.5, (n, 82)), rng.normal(0, 0.3, (n, 15))) for n in lengths]


def gru_cell(x, state, w_ih, b_ih, w_hh, b_hh):
    """torch ``GRUCell`` equations written out (gate order r, g, n), autograd through every op."""
    gi, gh = x @ w_ih.T + b_ih, state @ w_hh.T + b_hh
    k = state.shape[1]
    r = torch.sigmoid(gi[:, :k] + gh[:, :k])
    g = torch.sigmoid(gi[:, k : 2 * k] + gh[:, k : 2 * k])
    n = torch.tanh(gi[:, 2 * k :] + r * gh[:, 2 * k :])
    return (1.0 - g) * n + g * state


def _graph_call(m: TGraphModel, p, beta, h):
    """One call of the core's equations with a dense W (n, n), written out per call (the reference)."""
    w = torch.zeros(m.n, m.n, dtype=m.b.dtype).index_put((m.src, m.dst), m.w_values(), accumulate=True)
    e = torch.tanh(p.new_zeros(p.shape[0], m.E_d.shape[1]) @ m.E_d.T + m.b_E)
    beta = gru_cell(torch.cat([e, p], 1), beta, m.W_ih, m.b_ih, m.W_hh, m.b_hh)
    z = torch.relu(beta @ m.Q.T + m.b_z)
    u = torch.cat([p, z], 1) @ m.P.T + m.b_P
    al = m.alpha()
    h = (1 - al) * h + al * torch.relu(h @ w + u @ m.B + m.b)
    return h[:, m.mn_idx] @ m.C.T + m.b_C, beta, h


def _gru_call(m: GRUCoreModel, p, beta, h):
    e = torch.tanh(p.new_zeros(p.shape[0], m.E_d.shape[1]) @ m.E_d.T + m.b_E)
    beta = gru_cell(torch.cat([e, p], 1), beta, m.W_ih, m.b_ih, m.W_hh, m.b_hh)
    z = torch.relu(beta @ m.Q.T + m.b_z)
    u = torch.cat([p, z], 1) @ m.P.T + m.b_P
    h = gru_cell(u, h, m.Wc_ih, m.bc_ih, m.Wc_hh, m.bc_hh)
    return h @ m.C.T + m.b_C, beta, h


def _grads(model, loss) -> dict[str, torch.Tensor]:
    names, prm = zip(*model.named_parameters(), strict=True)
    return dict(zip(names, torch.autograd.grad(loss, prm, allow_unused=True), strict=True))


@pytest.mark.parametrize("kind", ["ei_graph", "gru"])
def test_sequence_loss_and_gradients_equal_the_per_call_reference(con, kind: str) -> None:
    if kind == "gru":
        model, call = GRUCoreModel(init_gru_params(con, seed=0), dtype=torch.float64), _gru_call
    else:
        model, call = TGraphModel(init_params(con, seed=0), dtype=torch.float64), _graph_call
    batch = make_batch(_episodes([12, 12, 12]))
    p, y = batch.p.double(), batch.labels.double()
    beta, h = model.zero_state(3)
    h = h + 0.3  # a non-zero carried state
    a, *_ = model.forward_sequence(p, None, beta, h)
    loss = ((a - y) ** 2).mean(dim=2).sum()
    ref = torch.zeros((), dtype=torch.float64)
    rb, rh = beta, h
    for t in range(p.shape[0]):
        ra, rb, rh = call(model, p[t], rb, rh)
        ref = ref + ((ra - y[t]) ** 2).mean(dim=1).sum()
    assert abs(loss.item() - ref.item()) <= 1e-10 * abs(ref.item())
    got, want = _grads(model, loss), _grads(model, ref)
    for name, g in got.items():
        r = want[name]
        if r is None:  # the reference does not use it: neither may the sequence path
            assert g is None or not g.any(), name
            continue
        assert g is not None, name
        assert float((g - r).abs().max()) <= 1e-9 * max(1.0, float(r.abs().max())), name


def test_ended_episodes_leave_the_update_unchanged(con) -> None:
    """A batch whose episodes end at 5 and 12 of 30 calls updates exactly as the same batch run with every
    row in every chunk (the masked per-call loop the learner is defined by), float64."""
    params = init_params(con, seed=0)
    batch = make_batch(_episodes([30, 12, 5]))
    batch = type(batch)(batch.p.double(), batch.labels.double(), batch.mask.double())
    fast = TGraphModel(params, dtype=torch.float64)
    ref = TGraphModel(params, dtype=torch.float64)
    stats = tbptt_update(fast, torch.optim.Adam(fast.parameters(), lr=1e-3), batch, 10, 1.0)
    opt = torch.optim.Adam(ref.parameters(), lr=1e-3)
    beta, h = ref.zero_state(3)
    total = 0.0
    for start in range(0, 30, 10):
        err = torch.zeros((), dtype=torch.float64)
        for t in range(start, start + 10):
            a, beta, h, _ = ref(batch.p[t], None, beta, h)
            err = err + (((a - batch.labels[t]) ** 2).mean(dim=1) * batch.mask[t]).sum()
        opt.zero_grad()
        (err / batch.mask[start : start + 10].sum()).backward()
        torch.nn.utils.clip_grad_norm_(ref.parameters(), 1.0)
        opt.step()
        ref.project_()
        beta, h = beta.detach(), h.detach()
        total += float(err)
    assert stats.steps == 3 and stats.samples == 47
    assert abs(stats.loss - total / 47) <= 1e-12
    for (name, x), y in zip(fast.named_parameters(), ref.parameters(), strict=True):
        assert float((x - y).abs().max()) <= 1e-12, name
