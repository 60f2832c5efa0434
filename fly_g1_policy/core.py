"""float64 NumPy reference of the T_graph controller: projection, core, readout and the depth branch.

All vectors are row vectors (batch-first). With ``x = [E_d(d), p]`` (114), one policy call is

    e      = tanh(vec(d) E^T + b_E)                                   depth encoder E_d, (32,)
    beta'  = GRU(x, beta)                                              upstream state (256,), eq. upstream
    z      = ReLU(beta' Q^T + b_z)                                     descending bottleneck (128,)
    u      = [p, z] P^T + b_P                                          projection (64,), eq. projection
    h'     = (1 - alpha) * h + alpha * ReLU(h W + u B + b)             core (3609,), eq. core / cell
    a      = h'[S_M] C^T + b_C                                         readout (15,), eq. readout

GRU (torch ``GRUCell`` gate order r, g, n):
    r = sigma(x W_ir^T + b_ir + beta W_hr^T + b_hr),  g = sigma(x W_ig^T + b_ig + beta W_hg^T + b_hg),
    n = tanh(x W_in^T + b_in + r * (beta W_hn^T + b_hn)),  beta' = (1 - g) * n + g * beta.

W lives on the connectome's fixed support with Dale signs: W_ij = D_i |w_ij| (D = row sign). alpha is
bounded: alpha = lo + (hi - lo) sigmoid(theta). This module is the ground truth for every other form
(torch model, ONNX checkpoint).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import numpy as np

from fly_g1_policy.connectome import Connectome
from fly_g1_policy.schemas import CoreConfig
from fly_g1_sim.typed_config import load

ARRAY_FIELDS: tuple[str, ...] = (
    "P", "b_P", "src", "dst", "w_mag", "dale", "B", "b", "theta", "mn_idx", "C", "b_C",
    "E_d", "b_E", "W_ih", "b_ih", "W_hh", "b_hh", "Q", "b_z",
)  # fmt: skip
INDEX_FIELDS: frozenset[str] = frozenset({"src", "dst", "mn_idx"})


class UpstreamShapes:
    """Sizes of the parts every core kind shares (upstream GRU W_hh, bottleneck Q, projection P, depth
    encoder E_d), read from the arrays of a parameter dataclass that has them."""

    W_hh: np.ndarray
    Q: np.ndarray
    P: np.ndarray
    E_d: np.ndarray

    @property
    def n_beta(self) -> int:
        return int(self.W_hh.shape[1])

    @property
    def n_z(self) -> int:
        return int(self.Q.shape[0])

    @property
    def n_obs(self) -> int:
        return int(self.P.shape[1] - self.Q.shape[0])

    @property
    def depth_size(self) -> int:
        return int(self.E_d.shape[1])


@dataclass
class Params(UpstreamShapes):
    """All parameters of one controller (float64 arrays; index arrays int64).

    Shapes (n = 3609 core states, nnz = non-zeros of W):
        P (64, 210), b_P (64,)                       projection of [p (82), z (128)]
        src, dst (nnz,), w_mag (nnz,) >= 0           support and magnitudes of W (row src -> column dst)
        dale (n,) in {-1, +1}                        row sign D (annotation 0 -> unsigned rule)
        B (64, n), b (n,)                            dense input to the core and core bias
        theta (n,), alpha_lo, alpha_hi               alpha = lo + (hi - lo) sigmoid(theta)
        mn_idx (135,), C (15, 135), b_C (15,)        readout from the MN-labelled entries
        E_d (32, 1152), b_E (32,)                    depth encoder
        W_ih (768, 114), b_ih (768,), W_hh (768, 256), b_hh (768,)   GRU of the upstream state
        Q (128, 256), b_z (128,)                     descending bottleneck
    """

    P: np.ndarray
    b_P: np.ndarray  # noqa: N815 - paper notation
    src: np.ndarray
    dst: np.ndarray
    w_mag: np.ndarray
    dale: np.ndarray
    B: np.ndarray
    b: np.ndarray
    theta: np.ndarray
    mn_idx: np.ndarray
    C: np.ndarray
    b_C: np.ndarray  # noqa: N815 - paper notation
    E_d: np.ndarray
    b_E: np.ndarray  # noqa: N815 - paper notation
    W_ih: np.ndarray
    b_ih: np.ndarray
    W_hh: np.ndarray
    b_hh: np.ndarray
    Q: np.ndarray
    b_z: np.ndarray
    alpha_lo: float = 0.1
    alpha_hi: float = 0.8

    @property
    def n(self) -> int:
        """Number of core states."""
        return int(self.b.shape[0])

    @property
    def nnz(self) -> int:
        """Size of the support of W."""
        return int(self.src.shape[0])

    def alpha(self) -> np.ndarray:
        """(n,) update coefficient in (alpha_lo, alpha_hi)."""
        return self.alpha_lo + (self.alpha_hi - self.alpha_lo) / (1.0 + np.exp(-self.theta))

    def w_values(self) -> np.ndarray:
        """(nnz,) signed non-zeros of W: D[src] * |w|."""
        return self.dale[self.src] * self.w_mag

    def dense_w(self) -> np.ndarray:
        """(n, n) dense W (for analysis only; the controller never stores it)."""
        W = np.zeros((self.n, self.n))
        W[self.src, self.dst] = self.w_values()
        return W

    def sha256(self) -> str:
        """sha256 over every array (float64 / int64 little-endian, fixed field order) and the alpha range."""
        h = hashlib.sha256()
        for name in ARRAY_FIELDS:
            arr = getattr(self, name)
            dt = "<i8" if name in INDEX_FIELDS else "<f8"
            h.update(name.encode())
            h.update(np.ascontiguousarray(arr, dtype=dt).tobytes())
        h.update(np.array([self.alpha_lo, self.alpha_hi], "<f8").tobytes())
        return h.hexdigest()

    def copy(self) -> Params:
        return dataclasses.replace(self, **{k: getattr(self, k).copy() for k in ARRAY_FIELDS})


def _std(rule: str | float, fan_in: int) -> float:
    return 1.0 / np.sqrt(fan_in) if rule == "fan_in" else float(rule)


def _transform(weight: np.ndarray, name: str) -> np.ndarray:
    if name == "count":
        return weight.astype(np.float64)
    if name == "log1p":
        return np.log1p(weight)
    if name == "sqrt":
        return np.sqrt(weight)
    raise ValueError(f"unknown magnitude_transform {name!r}")


def recurrent_magnitudes(connectome: Connectome, gain: float, transform: str = "count") -> np.ndarray:
    """(nnz,) |w| with in-strength normalisation: every target column sums to ``gain``.

    The rule bounds the induced max-norm of W (max column abs-sum = gain), hence the spectral radius.
    """
    m = _transform(connectome.weight, transform)
    col = np.bincount(connectome.dst, weights=m, minlength=connectome.n)
    return gain * m / col[connectome.dst]


def init_params(connectome: Connectome, seed: int | None = None, cfg: CoreConfig | None = None) -> Params:
    """Initialise a controller on ``connectome`` (see ``config/core.yaml`` for every choice).

    Args:
        connectome: support, signs and MN selection.
        seed: RNG seed (default ``cfg.init.seed``).
        cfg: core configuration (default ``config/core.yaml``).
    """
    cfg = load("core") if cfg is None else cfg
    sz, ini, al = cfg.sizes, cfg.init, cfg.alpha
    rng = np.random.default_rng(int(ini.seed if seed is None else seed))
    n, n_obs, n_z, n_u = connectome.n, int(sz.n_obs), int(sz.n_z), int(sz.n_proj)
    n_beta, n_e, n_a = int(sz.n_beta), int(sz.n_depth_features), int(sz.n_actions)
    n_d = int(np.prod(sz.depth_shape))
    mn = connectome.mn_indices
    k = 1.0 / np.sqrt(n_beta)

    lo, hi = float(al.lo), float(al.hi)
    a0 = rng.uniform(float(al.init_lo), float(al.init_hi), n)
    q = (a0 - lo) / (hi - lo)
    return Params(
        P=rng.normal(0.0, _std(ini.projection_std, n_obs + n_z), (n_u, n_obs + n_z)),
        b_P=np.zeros(n_u),
        src=connectome.src.astype(np.int64).copy(),
        dst=connectome.dst.astype(np.int64).copy(),
        w_mag=recurrent_magnitudes(connectome, float(ini.recurrent_gain), ini.magnitude_transform),
        dale=connectome.dale_sign.copy(),
        B=rng.normal(0.0, _std(ini.input_std, n_u), (n_u, n)),
        b=np.full(n, float(ini.core_bias)),
        theta=np.log(q / (1.0 - q)),
        mn_idx=mn.copy(),
        C=rng.normal(0.0, _std(ini.readout_std, mn.shape[0]), (n_a, mn.shape[0])),
        b_C=np.zeros(n_a),
        E_d=rng.normal(0.0, _std(ini.depth_encoder_std, n_d), (n_e, n_d)),
        b_E=np.zeros(n_e),
        W_ih=rng.uniform(-k, k, (3 * n_beta, n_e + n_obs)),
        b_ih=rng.uniform(-k, k, 3 * n_beta),
        W_hh=rng.uniform(-k, k, (3 * n_beta, n_beta)),
        b_hh=rng.uniform(-k, k, 3 * n_beta),
        Q=rng.normal(0.0, _std(ini.descending_std, n_beta), (n_z, n_beta)),
        b_z=np.full(n_z, float(ini.descending_bias)),
        alpha_lo=lo,
        alpha_hi=hi,
    )


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def gru_cell(
    x: np.ndarray, state: np.ndarray, w_ih: np.ndarray, b_ih: np.ndarray, w_hh: np.ndarray, b_hh: np.ndarray
) -> np.ndarray:
    """torch ``GRUCell`` on row batches: x (B, in), state (B, m) -> (B, m); gates r, g, n."""
    gi = x @ w_ih.T + b_ih
    gh = state @ w_hh.T + b_hh
    m = state.shape[1]
    r = _sigmoid(gi[:, :m] + gh[:, :m])
    g = _sigmoid(gi[:, m : 2 * m] + gh[:, m : 2 * m])
    cand = np.tanh(gi[:, 2 * m :] + r * gh[:, 2 * m :])
    return (1.0 - g) * cand + g * state


def recurrent_input(params: Params, h: np.ndarray) -> np.ndarray:
    """h W for a batch of row vectors h (B, n) using the edge list; returns (B, n)."""
    bsz, n = h.shape
    contrib = h[:, params.src] * params.w_values()
    flat = (np.arange(bsz)[:, None] * n + params.dst[None, :]).ravel()
    return np.bincount(flat, weights=contrib.ravel(), minlength=bsz * n).reshape(bsz, n)


def upstream(
    params: Params, p: np.ndarray, depth: np.ndarray, beta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Depth branch: (beta', z) from p (B, 82), depth (B, 36, 32) or (B, 1152), beta (B, 256)."""
    d = depth.reshape(depth.shape[0], -1)
    e = np.tanh(d @ params.E_d.T + params.b_E)
    x = np.concatenate([e, p], axis=1)
    beta_next = gru_cell(x, beta, params.W_ih, params.b_ih, params.W_hh, params.b_hh)
    z = np.maximum(beta_next @ params.Q.T + params.b_z, 0.0)
    return beta_next, z


def core_update(params: Params, u: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Eq. core: h' = (1 - alpha) h + alpha ReLU(h W + u B + b); u (B, 64), h (B, n) -> (B, n)."""
    alpha = params.alpha()
    drive = recurrent_input(params, h) + u @ params.B + params.b
    return (1.0 - alpha) * h + alpha * np.maximum(drive, 0.0)


def step(
    params: Params, p: np.ndarray, depth: np.ndarray | None, beta: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One policy call. Inputs are single rows (82,), (36, 32)|(1152,), (256,), (n,) or batches (B, ...).

    Returns ``(a, beta_next, h_next, z)`` with shapes (15,), (256,), (n,), (128,) (batched: leading B).
    ``depth=None`` means the normalised-zero depth array.
    """
    p = np.asarray(p, dtype=np.float64)
    single = p.ndim == 1
    p2 = p[None] if single else p
    bsz = p2.shape[0]
    if depth is None:
        d2 = np.zeros((bsz, params.depth_size))
    else:
        d2 = np.asarray(depth, dtype=np.float64).reshape(bsz, -1)
    beta2 = np.asarray(beta, dtype=np.float64).reshape(bsz, -1)
    h2 = np.asarray(h, dtype=np.float64).reshape(bsz, -1)
    beta_next, z = upstream(params, p2, d2, beta2)
    u = np.concatenate([p2, z], axis=1) @ params.P.T + params.b_P
    h_next = core_update(params, u, h2)
    a = h_next[:, params.mn_idx] @ params.C.T + params.b_C
    if single:
        return a[0], beta_next[0], h_next[0], z[0]
    return a, beta_next, h_next, z


def zero_state(params: Params) -> tuple[np.ndarray, np.ndarray]:
    """(beta, h) at reset: zeros of shapes (256,), (n,)."""
    return np.zeros(params.n_beta), np.zeros(params.n)


# ----------------------------------------------------------------------------------------------------------
# Recurrent-gain diagnostics
# ----------------------------------------------------------------------------------------------------------


def spectral_norm(params: Params, iters: int = 100, seed: int = 0) -> float:
    """Largest singular value of W, by power iteration on W^T W (edge list only)."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=params.n)
    w = params.w_values()
    s = 0.0
    for _ in range(iters):
        v /= np.linalg.norm(v)
        y = np.bincount(params.dst, weights=v[params.src] * w, minlength=params.n)  # v W
        x = np.bincount(params.src, weights=y[params.dst] * w, minlength=params.n)  # (v W) W^T
        s = float(np.sqrt(np.linalg.norm(x)))
        v = x
    return s


def gain_report(params: Params, n_calls: int = 600, seed: int = 1, p_std: float = 1.0) -> dict[str, float]:
    """Run the core for ``n_calls`` calls of one constant random input from zero state.

    Returns max-norm induced gain of W (max column abs-sum), spectral radius bound, spectral norm, the
    contraction factor bound, and the rollout's norms: final |h|, |h| of the same input with W = 0
    (feedforward), final step change, and the recurrent share |h W| / |u B + b| at the end.
    """
    rng = np.random.default_rng(seed)
    p = rng.normal(0.0, p_std, (1, params.n_obs))
    beta, h = (x[None] for x in zero_state(params))
    z = np.maximum(beta @ params.Q.T + params.b_z, 0.0)
    u = np.concatenate([p, z], axis=1) @ params.P.T + params.b_P
    ff = params.copy()
    ff.w_mag = np.zeros_like(ff.w_mag)
    h_ff = np.zeros_like(h)
    norms = []
    for _ in range(n_calls):
        h_prev = h
        h = core_update(params, u, h)
        h_ff = core_update(ff, u, h_ff)
        norms.append(float(np.linalg.norm(h)))
    col = np.bincount(params.dst, weights=np.abs(params.w_values()), minlength=params.n)
    g_inf = float(col.max())
    rec = recurrent_input(params, h)
    ext = u @ params.B + params.b
    return {
        "max_in_strength": g_inf,
        "contraction_bound": float(1.0 - params.alpha().min() * (1.0 - g_inf)),
        "spectral_norm": spectral_norm(params),
        "h_norm_final": norms[-1],
        "h_norm_max": float(max(norms)),
        "h_norm_feedforward": float(np.linalg.norm(h_ff)),
        "h_max_abs": float(np.abs(h).max()),
        "active_fraction": float((h > 1e-9).mean()),
        "last_step_change": float(np.abs(h - h_prev).max()),
        "recurrent_share": float(np.linalg.norm(rec) / np.linalg.norm(ext)),
        "drive_max_abs": float(np.abs(ext).max()),
    }
