"""Trainable torch module of the T_graph controller, with exactly the equations of :mod:`fly_g1_policy.core`.

Parametrisation (what training may change, what stays exact):
    * W: the support (``src``, ``dst``) and the Dale row signs are fixed buffers; the trainable edge
      magnitudes ``w_mag`` are used as ``clamp(w_mag, min=0)`` in the forward pass and clamped in place by
      :meth:`TGraphModel.project_` after each optimiser step (flyvis-style), so signs and support stay exact
      and :meth:`to_params` / :meth:`from_params` round-trip bit-exactly.
    * alpha = lo + (hi - lo) sigmoid(theta) per core entry (trainable theta; bounds fixed).
    * P, b_P, B, b, C, b_C, depth encoder, GRU, Q, b_z: unconstrained.

Sparse recurrence: ``h W`` as an edge-list gather of ``h^T`` rows at ``src`` times w followed by
``index_add_`` over ``dst`` (default, fastest forward+backward) or ``torch.sparse.mm`` with a coalesced COO
matrix (``sparse='coo'``, fastest forward only); timings in :meth:`TGraphModel.recurrent_input`.
Batch-first; float32 by default. :class:`GRUCoreModel` is the dense-GRU control arm
(:mod:`fly_g1_policy.gru_core`) with the same forward signature.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from fly_g1_policy.core import Params
from fly_g1_policy.gru_core import ARRAY_FIELDS as GRU_ARRAY_FIELDS
from fly_g1_policy.gru_core import GRUParams


def gru_cell(
    x: torch.Tensor, state: torch.Tensor, w_ih: torch.Tensor, b_ih: torch.Tensor, w_hh: torch.Tensor,
    b_hh: torch.Tensor,
) -> torch.Tensor:  # fmt: skip
    """torch ``GRUCell`` equations on batches (as :func:`fly_g1_policy.core.gru_cell`): x (B, in),
    state (B, m) -> (B, m)."""
    gi = x @ w_ih.T + b_ih
    gh = state @ w_hh.T + b_hh
    m = state.shape[1]
    r = torch.sigmoid(gi[:, :m] + gh[:, :m])
    g = torch.sigmoid(gi[:, m : 2 * m] + gh[:, m : 2 * m])
    cand = torch.tanh(gi[:, 2 * m :] + r * gh[:, 2 * m :])
    return (1.0 - g) * cand + g * state


def _p(x: np.ndarray, dtype: torch.dtype) -> nn.Parameter:
    return nn.Parameter(torch.as_tensor(np.asarray(x), dtype=dtype).clone())


class TGraphModel(nn.Module):
    """Batched T_graph controller: ``forward(p, depth, beta, h) -> (a, beta_next, h_next, z)``.

    Shapes: p (B, 82), depth (B, 36, 32) or (B, 1152), beta (B, 256), h (B, n) ->
    a (B, 15), beta_next (B, 256), h_next (B, n), z (B, 128).
    """

    def __init__(self, params: Params, dtype: torch.dtype = torch.float32, sparse: str = "index_add") -> None:
        super().__init__()
        if sparse not in ("index_add", "coo"):
            raise ValueError(f"sparse must be 'index_add' or 'coo', got {sparse!r}")
        self.sparse = sparse
        self.alpha_lo = float(params.alpha_lo)
        self.alpha_hi = float(params.alpha_hi)
        self.n = params.n
        self.n_beta = params.n_beta
        self.register_buffer("src", torch.as_tensor(params.src, dtype=torch.long).clone())
        self.register_buffer("dst", torch.as_tensor(params.dst, dtype=torch.long).clone())
        self.register_buffer("mn_idx", torch.as_tensor(params.mn_idx, dtype=torch.long).clone())
        perm = np.lexsort((params.src, params.dst))  # order of W^T entries (row dst, column src)
        self.register_buffer("_coo_perm", torch.as_tensor(perm, dtype=torch.long), persistent=False)
        self.register_buffer(
            "_coo_idx",
            torch.as_tensor(np.stack([params.dst[perm], params.src[perm]]), dtype=torch.long),
            persistent=False,
        )
        self.register_buffer("dale", torch.as_tensor(params.dale, dtype=dtype).clone())
        self.w_mag = _p(params.w_mag, dtype)
        self.theta = _p(params.theta, dtype)
        for name in (
            "P",
            "b_P",
            "B",
            "b",
            "C",
            "b_C",
            "E_d",
            "b_E",
            "W_ih",
            "b_ih",
            "W_hh",
            "b_hh",
            "Q",
            "b_z",
        ):
            setattr(self, name, _p(getattr(params, name), dtype))

    @classmethod
    def from_params(
        cls, params: Params, dtype: torch.dtype = torch.float32, sparse: str = "index_add"
    ) -> TGraphModel:
        """Build a module holding a copy of ``params``."""
        return cls(params, dtype=dtype, sparse=sparse)

    def to_params(self) -> Params:
        """The current parameters as float64 NumPy :class:`Params` (magnitudes clamped at 0)."""

        def a(t: torch.Tensor) -> np.ndarray:
            return t.detach().cpu().to(torch.float64).numpy().copy()

        return Params(
            P=a(self.P),
            b_P=a(self.b_P),
            src=self.src.cpu().numpy().astype(np.int64).copy(),
            dst=self.dst.cpu().numpy().astype(np.int64).copy(),
            w_mag=a(self.w_mag.clamp(min=0.0)),
            dale=a(self.dale),
            B=a(self.B),
            b=a(self.b),
            theta=a(self.theta),
            mn_idx=self.mn_idx.cpu().numpy().astype(np.int64).copy(),
            C=a(self.C),
            b_C=a(self.b_C),
            E_d=a(self.E_d),
            b_E=a(self.b_E),
            W_ih=a(self.W_ih),
            b_ih=a(self.b_ih),
            W_hh=a(self.W_hh),
            b_hh=a(self.b_hh),
            Q=a(self.Q),
            b_z=a(self.b_z),
            alpha_lo=self.alpha_lo,
            alpha_hi=self.alpha_hi,
        )

    @torch.no_grad()
    def project_(self) -> None:
        """Clamp edge magnitudes to >= 0 in place (call after every optimiser step)."""
        self.w_mag.clamp_(min=0.0)

    def alpha(self) -> torch.Tensor:
        """(n,) update coefficient in (alpha_lo, alpha_hi)."""
        return self.alpha_lo + (self.alpha_hi - self.alpha_lo) * torch.sigmoid(self.theta)

    def w_values(self) -> torch.Tensor:
        """(nnz,) signed non-zeros D[src] * |w| of W."""
        return self.dale[self.src] * self.w_mag.clamp(min=0.0)

    def recurrent_input(self, h: torch.Tensor) -> torch.Tensor:
        """h W for h (B, n) -> (B, n) on the fixed support.

        ``index_add``: gather rows of h^T (n, B) at ``src``, scale by w, ``index_add_`` into ``dst``.
        ``coo``: ``torch.sparse.mm`` with the coalesced COO matrix W^T. Measured on this 2-core machine
        (1 thread, batch 64, float32, synthetic 101,263-edge support): index_add 11 ms forward / 34 ms
        forward+backward; coo 6 ms / 51 ms; the (B, nnz) gather layout 25 ms / 47 ms. index_add is the
        default (best for training); coo is the faster inference-only choice.
        """
        w = self.w_values()
        if self.sparse == "coo":
            wt = torch.sparse_coo_tensor(
                self._coo_idx, w[self._coo_perm], (self.n, self.n), is_coalesced=True, check_invariants=False
            )  # W^T, rows = targets
            return torch.sparse.mm(wt, h.T).T
        hT = h.T.contiguous()
        out = torch.zeros_like(hT).index_add_(0, self.dst, hT[self.src] * w[:, None])
        return out.T

    def upstream(
        self, p: torch.Tensor, depth: torch.Tensor, beta: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Depth branch: (beta', z) (see :func:`fly_g1_policy.core.upstream`)."""
        e = torch.tanh(depth.reshape(depth.shape[0], -1) @ self.E_d.T + self.b_E)
        x = torch.cat([e, p], dim=1)
        beta_next = gru_cell(x, beta, self.W_ih, self.b_ih, self.W_hh, self.b_hh)
        z = torch.relu(beta_next @ self.Q.T + self.b_z)
        return beta_next, z

    def project(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(beta', z, u): the depth branch and the projection u = [p, z] P^T + b_P (64) that every core kind
        reads; ``depth=None`` is the normalised-zero depth array."""
        if depth is None:
            depth = p.new_zeros(p.shape[0], self.E_d.shape[1])
        beta_next, z = self.upstream(p, depth, beta)
        return beta_next, z, torch.cat([p, z], dim=1) @ self.P.T + self.b_P

    def forward(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """One policy call for a batch; ``depth=None`` is the normalised-zero depth array."""
        beta_next, z, u = self.project(p, depth, beta)
        alpha = self.alpha()
        drive = self.recurrent_input(h) + u @ self.B + self.b
        h_next = (1.0 - alpha) * h + alpha * torch.relu(drive)
        a = h_next[:, self.mn_idx] @ self.C.T + self.b_C
        return a, beta_next, h_next, z

    def zero_state(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(beta, h) zeros of shapes (batch, 256), (batch, n)."""
        dt, dev = self.b.dtype, self.b.device
        return torch.zeros(batch, self.n_beta, dtype=dt, device=dev), torch.zeros(
            batch, self.n, dtype=dt, device=dev
        )


class GRUCoreModel(nn.Module):
    """Batched GRU-arm controller (:mod:`fly_g1_policy.gru_core`): the T_graph upstream and projection,
    a dense ``GRUCell`` core of H units and a readout of every unit; same forward signature and shapes as
    :class:`TGraphModel` with h (B, H). Every array is an unconstrained parameter (:meth:`project_` is a
    no-op)."""

    upstream = TGraphModel.upstream
    project = TGraphModel.project

    def __init__(self, params: GRUParams, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.n = params.n
        self.n_beta = params.n_beta
        for name in GRU_ARRAY_FIELDS:
            setattr(self, name, _p(getattr(params, name), dtype))

    @classmethod
    def from_params(cls, params: GRUParams, dtype: torch.dtype = torch.float32) -> GRUCoreModel:
        """Build a module holding a copy of ``params``."""
        return cls(params, dtype=dtype)

    def to_params(self) -> GRUParams:
        """The current parameters as float64 NumPy :class:`GRUParams`."""
        return GRUParams(
            **{k: getattr(self, k).detach().cpu().to(torch.float64).numpy().copy() for k in GRU_ARRAY_FIELDS}
        )

    def project_(self) -> None:
        """Nothing to project (no constraint on the GRU arm)."""

    def forward(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """One policy call for a batch; ``depth=None`` is the normalised-zero depth array."""
        beta_next, z, u = self.project(p, depth, beta)
        h_next = gru_cell(u, h, self.Wc_ih, self.bc_ih, self.Wc_hh, self.bc_hh)
        a = h_next @ self.C.T + self.b_C
        return a, beta_next, h_next, z

    def zero_state(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(beta, h) zeros of shapes (batch, 256), (batch, H)."""
        dt, dev = self.C.dtype, self.C.device
        return torch.zeros(batch, self.n_beta, dtype=dt, device=dev), torch.zeros(
            batch, self.n, dtype=dt, device=dev
        )
