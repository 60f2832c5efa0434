"""The float64 reference: shapes, alpha range, Dale signs and support, recurrence, bounded gain."""

from __future__ import annotations

import numpy as np
import pytest

from fly_g1_policy.connectome import Connectome, build_connectome
from fly_g1_policy.core import Params, gain_report, init_params, recurrent_input, step, zero_state
from fly_g1_sim.typed_config import load, replace


@pytest.fixture(scope="module")
def con() -> Connectome:
    return build_connectome()


@pytest.fixture(scope="module")
def params(con: Connectome) -> Params:
    return init_params(con, seed=0)


def test_shapes_single_and_batch(params: Params) -> None:
    rng = np.random.default_rng(0)
    beta, h = zero_state(params)
    p = rng.normal(size=(3, 82))
    d = rng.normal(size=(3, 36, 32))
    a, b1, h1, z = step(params, p, d, np.tile(beta, (3, 1)), np.tile(h, (3, 1)))
    assert a.shape == (3, 15) and b1.shape == (3, 256) and h1.shape == (3, 3609) and z.shape == (3, 128)
    a0, _b0, h0, _z0 = step(params, p[1], d[1], beta, h)
    assert a0.shape == (15,) and h0.shape == (3609,)
    np.testing.assert_allclose(a0, a[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h0, h1[1], rtol=0, atol=1e-12)
    assert np.all(h1 >= 0) and np.all(z >= 0)
    assert params.P.shape == (64, 210) and params.B.shape == (64, 3609) and params.C.shape == (15, 135)


def test_alpha_bounded(params: Params) -> None:
    cfg = load("core").alpha
    al = params.alpha()
    assert al.min() >= cfg.init_lo - 1e-12 and al.max() <= cfg.init_hi + 1e-12
    extreme = params.copy()
    extreme.theta = np.linspace(-50, 50, params.n)
    al = extreme.alpha()
    assert al.min() >= cfg.lo and al.max() <= cfg.hi


def test_dale_signs_and_fixed_support(params: Params, con: Connectome) -> None:
    assert np.array_equal(params.src, con.src) and np.array_equal(params.dst, con.dst)
    assert np.all(params.w_mag > 0)
    w = params.w_values()
    assert np.array_equal(np.sign(w), con.dale_sign[con.src])
    assert np.array_equal(params.mn_idx, con.mn_indices)


def test_recurrence_is_rows_of_w(params: Params) -> None:
    for i in (0, 1500, 3608, int(params.src[params.src == params.dst][0])):
        e = np.zeros((1, params.n))
        e[0, i] = 1.0
        row = np.zeros(params.n)
        m = params.src == i
        row[params.dst[m]] = params.w_values()[m]
        np.testing.assert_array_equal(recurrent_input(params, e)[0], row)


def test_gain_bounded_over_600_calls(params: Params) -> None:
    g = load("core").gain_check
    r = gain_report(params, int(g.n_calls), int(g.seed), float(g.p_std))
    gain = load("core").init.recurrent_gain
    assert r["max_in_strength"] == pytest.approx(gain)
    assert r["contraction_bound"] < 1.0
    # no explosion: |h|_inf <= |drive|_inf / (1 - gain); no dying out: comparable to the W = 0 response
    assert r["h_max_abs"] <= r["drive_max_abs"] / (1.0 - gain) + 1e-9
    assert 0.5 * r["h_norm_feedforward"] < r["h_norm_final"] < 10 * r["h_norm_feedforward"]
    assert r["last_step_change"] < 1e-6
    assert 0.05 < r["recurrent_share"] < 2.0


def test_descending_bias_option(con: Connectome) -> None:
    cfg = load("core")
    cfg = replace(cfg, init=replace(cfg.init, descending_bias=-3.0))
    prm = init_params(con, seed=0, cfg=cfg)
    assert np.all(prm.b_z == -3.0)
    assert prm.sha256() != init_params(con, seed=0).sha256()
    assert init_params(con, seed=0).sha256() == init_params(con, seed=0).sha256()
