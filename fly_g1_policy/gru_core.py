"""float64 NumPy reference of the dense-GRU control core (issue 22, arm 4: "a dense GRU with the same number
of trainable parameters").

GRU arm. Everything but the core is the T_graph controller's (:mod:`fly_g1_policy.core`): the depth
encoder E_d, the upstream GRU state beta (256), the bottleneck z (128) and the projection u = [p, z] P^T +
b_P (64). The core is one dense ``GRUCell`` of hidden size H instead of the connectome-shaped recurrence, and
the readout reads every hidden unit:

    h'  = GRUCell(u, h)          gates r, g, n in torch ``GRUCell`` order (as the upstream GRU, core.py)
    a   = h' C^T + b_C           C (15, H)

Parameter matching: the trainable arrays that differ between the arms are the cores'. The graph core has
``nnz + n_u n + 2 n + n_a n_MN + n_a`` (w_mag, B, b, theta, C, b_C), the GRU core
``3H (n_u + H) + 6H + n_a H + n_a`` (two weight matrices, two bias vectors of 3H, C, b_C); H is the integer
that makes the two closest (:func:`matched_hidden`). For the shipped connectome (n = 3609, nnz = 101,263,
135 MN): 341,497 against H = 304 with 342,015 (H = 303: 339,981). A subsampled or synthetic connectome gets
its own H. Both counts are written to the checkpoint metadata (``parameters``).

Initialisation: the shared arrays are exactly :func:`fly_g1_policy.core.init_params`'s for the same seed
(so the arms differ only by the core); the core's GRU weights and biases ~ U(-1/sqrt(H), 1/sqrt(H)) (torch
convention) and C ~ N(0, 1/H) (config/core.yaml ``readout_std``), drawn from ``default_rng([seed, 22])``.

Training selects the arm with ``core_kind: gru`` (:mod:`fly_g1_policy.cores`); the checkpoint has the T_graph
inputs and outputs (h of shape [1, H]) and metadata ``core: gru``, so TGraph, the study and rl.select /
rl.evaluate ``--controller t_graph`` run it unchanged. Its labels give every hidden unit the class and group
``GRU`` (a GRU has no DN / IN / MN).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass

import numpy as np

from fly_g1_policy.connectome import Connectome
from fly_g1_policy.core import UpstreamShapes, _std, gru_cell, init_params, upstream
from fly_g1_policy.schemas import CoreConfig
from fly_g1_sim.typed_config import load

KIND = "gru"
"""The core kind's name (train config ``core_kind``, checkpoint metadata ``core``)."""
SHARED_FIELDS: tuple[str, ...] = (
    "P", "b_P", "E_d", "b_E", "W_ih", "b_ih", "W_hh", "b_hh", "Q", "b_z",
)  # fmt: skip
"""Arrays the GRU arm shares with the graph arm (same names, shapes and initialisation)."""
CORE_FIELDS: tuple[str, ...] = ("Wc_ih", "bc_ih", "Wc_hh", "bc_hh", "C", "b_C")
"""The GRU core's own arrays."""
ARRAY_FIELDS: tuple[str, ...] = SHARED_FIELDS + CORE_FIELDS
INIT_STREAM = 22
"""Second entry of the seed sequence of the core's own draws (issue 22)."""


@dataclass
class GRUParams(UpstreamShapes):
    """All parameters of one GRU-arm controller (float64 arrays).

    Shapes (H hidden units):
        P (64, 210), b_P (64,)                                projection of [p (82), z (128)]
        Wc_ih (3H, 64), bc_ih (3H,), Wc_hh (3H, H), bc_hh (3H,)  core GRUCell (gates r, g, n)
        C (15, H), b_C (15,)                                  readout from every hidden unit
        E_d, b_E, W_ih, b_ih, W_hh, b_hh, Q, b_z              as :class:`fly_g1_policy.core.Params`
    """

    P: np.ndarray
    b_P: np.ndarray  # noqa: N815 - paper notation
    Wc_ih: np.ndarray
    bc_ih: np.ndarray
    Wc_hh: np.ndarray
    bc_hh: np.ndarray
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

    @property
    def n(self) -> int:
        """Number of core states (hidden units H)."""
        return int(self.Wc_hh.shape[1])

    @property
    def n_proj(self) -> int:
        return int(self.P.shape[0])

    def core_parameter_count(self) -> int:
        """Trainable parameters of the core (:func:`gru_core_parameter_count`)."""
        return sum(int(getattr(self, k).size) for k in CORE_FIELDS)

    def sha256(self) -> str:
        """sha256 over the kind and every array (float64 little-endian, fixed field order)."""
        h = hashlib.sha256(KIND.encode())
        for name in ARRAY_FIELDS:
            h.update(name.encode())
            h.update(np.ascontiguousarray(getattr(self, name), dtype="<f8").tobytes())
        return h.hexdigest()

    def copy(self) -> GRUParams:
        return dataclasses.replace(self, **{k: getattr(self, k).copy() for k in ARRAY_FIELDS})


# ----------------------------------------------------------------------------------------------------------
# Parameter matching
# ----------------------------------------------------------------------------------------------------------


def graph_core_parameter_count(n: int, nnz: int, n_readout: int, n_proj: int, n_actions: int) -> int:
    """Trainable parameters of the graph core: w_mag (nnz), B (n_proj x n), b (n), theta (n), C (n_actions
    x n_readout), b_C (n_actions)."""
    return nnz + n_proj * n + 2 * n + n_actions * n_readout + n_actions


def connectome_core_parameter_count(connectome: Connectome, cfg: CoreConfig | None = None) -> int:
    """:func:`graph_core_parameter_count` of the graph core on ``connectome`` (sizes of ``cfg``)."""
    sz = (load("core") if cfg is None else cfg).sizes
    return graph_core_parameter_count(
        connectome.n, connectome.nnz, int(connectome.mn_indices.shape[0]), int(sz.n_proj), int(sz.n_actions)
    )


def gru_core_parameter_count(hidden: int, n_proj: int, n_actions: int) -> int:
    """Trainable parameters of a GRU core of ``hidden`` units: 3H (n_proj + H) + 6H + n_actions H +
    n_actions."""
    h = int(hidden)
    return 3 * h * (n_proj + h) + 6 * h + n_actions * h + n_actions


def matched_hidden(target: int, n_proj: int, n_actions: int) -> int:
    """The hidden size H >= 1 minimising |gru_core_parameter_count(H) - target| (the smaller on a tie)."""
    b = 3 * n_proj + 6 + n_actions
    c = n_actions - int(target)
    root = (-b + math.sqrt(max(b * b - 12 * c, 0.0))) / 6.0
    low = max(1, math.floor(root))
    cands = {low, low + 1, max(1, low - 1)}
    return min(cands, key=lambda h: (abs(gru_core_parameter_count(h, n_proj, n_actions) - int(target)), h))


def matched_counts(connectome: Connectome, cfg: CoreConfig | None = None) -> dict[str, int]:
    """``hidden`` H, the GRU core's count and the graph core's count it matches, on ``connectome``."""
    cfg = load("core") if cfg is None else cfg
    sz = cfg.sizes
    target = connectome_core_parameter_count(connectome, cfg)
    hidden = matched_hidden(target, int(sz.n_proj), int(sz.n_actions))
    return {
        "hidden": hidden,
        "gru_core": gru_core_parameter_count(hidden, int(sz.n_proj), int(sz.n_actions)),
        "graph_core": target,
    }


# ----------------------------------------------------------------------------------------------------------
# Initialisation and one call
# ----------------------------------------------------------------------------------------------------------


def init_gru_params(
    connectome: Connectome, seed: int | None = None, cfg: CoreConfig | None = None, hidden: int | None = None
) -> GRUParams:
    """Initialise a GRU-arm controller matched to the graph core on ``connectome`` (see module docstring).

    Args:
        connectome: the graph whose core's parameter count H is matched to (and whose init the shared
            arrays repeat).
        seed: RNG seed (default ``cfg.init.seed``).
        cfg: core configuration (default ``config/core.yaml``).
        hidden: H (default :func:`matched_hidden` of the graph core's count).
    """
    cfg = load("core") if cfg is None else cfg
    seed = int(cfg.init.seed if seed is None else seed)
    shared = init_params(connectome, seed=seed, cfg=cfg)
    h = matched_counts(connectome, cfg)["hidden"] if hidden is None else int(hidden)
    n_u, n_a = int(cfg.sizes.n_proj), int(cfg.sizes.n_actions)
    rng = np.random.default_rng([seed, INIT_STREAM])
    k = 1.0 / np.sqrt(h)
    return GRUParams(
        **{f: getattr(shared, f).copy() for f in SHARED_FIELDS},
        Wc_ih=rng.uniform(-k, k, (3 * h, n_u)),
        bc_ih=rng.uniform(-k, k, 3 * h),
        Wc_hh=rng.uniform(-k, k, (3 * h, h)),
        bc_hh=rng.uniform(-k, k, 3 * h),
        C=rng.normal(0.0, _std(cfg.init.readout_std, h), (n_a, h)),
        b_C=np.zeros(n_a),
    )


def step(
    params: GRUParams, p: np.ndarray, depth: np.ndarray | None, beta: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One policy call, as :func:`fly_g1_policy.core.step` with the GRU core: returns (a, beta', h', z)."""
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
    beta_next, z = upstream(params, p2, d2, beta2)  # type: ignore[arg-type]  # the shared fields
    u = np.concatenate([p2, z], axis=1) @ params.P.T + params.b_P
    h_next = gru_cell(u, h2, params.Wc_ih, params.bc_ih, params.Wc_hh, params.bc_hh)
    a = h_next @ params.C.T + params.b_C
    if single:
        return a[0], beta_next[0], h_next[0], z[0]
    return a, beta_next, h_next, z


def zero_state(params: GRUParams) -> tuple[np.ndarray, np.ndarray]:
    """(beta, h) at reset: zeros of shapes (256,), (H,)."""
    return np.zeros(params.n_beta), np.zeros(params.n)
