"""Trainable torch module of the T_graph controller, with exactly the equations of :mod:`fly_g1_policy.core`.

Parametrisation (what training may change, what stays exact):
    * W: the support (``src``, ``dst``) and the Dale row signs are fixed buffers; the trainable edge
      magnitudes ``w_mag`` are used as ``clamp(w_mag, min=0)`` in the forward pass and clamped in place by
      :meth:`TGraphModel.project_` after each optimiser step (flyvis-style), so signs and support stay exact
      and :meth:`to_params` / :meth:`from_params` round-trip bit-exactly.
    * alpha = lo + (hi - lo) sigmoid(theta) per core entry (trainable theta; bounds fixed).
    * P, b_P, B, b, C, b_C, depth encoder, GRU, Q, b_z: unconstrained.

Every call goes through :meth:`TGraphModel.forward_sequence` (T calls of B episodes; :meth:`forward` is the
case T = 1). What does not depend on the carried state is computed for all T calls at once: the depth
encoder (once for a zero depth), the input half of the upstream GRU, the bottleneck, the projection, the
core input u B + b and the readout. The per-call loops hold only the upstream GRU's recurrent half and the
core recurrence, each one autograd node with a hand-written backward: :class:`_GRUSequence` (the weight
gradients of the T calls in one product) and :class:`_GraphRecurrence` (per call one CSR sparse product
with W^T forward and one with W backward; the gradient of the T calls' edge magnitudes one sampled
product (SDDMM) of the stacked states and drive gradients). The core runs in column
layout (n, T, B) inside the model. Batch-first at the interface; float32 by default.
:class:`GRUCoreModel` is the dense-GRU control arm (:mod:`fly_g1_policy.gru_core`) with the same forward
signature.
"""

from __future__ import annotations

import warnings

import numpy as np
import torch
from torch import nn

from fly_g1_policy.core import Params
from fly_g1_policy.gru_core import ARRAY_FIELDS as GRU_ARRAY_FIELDS
from fly_g1_policy.gru_core import GRUParams

warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta state")


class _GRUSequence(torch.autograd.Function):
    """T calls of the torch ``GRUCell`` equations (gate order r, g, n) given the input halves:
    gi (T, B, 3m) = x_t W_ih^T + b_ih, state (B, m), w_hh (3m, m), b_hh (3m,) -> states (T, B, m).

    Per call: gh = state W_hh^T + b_hh, r, g = sigma(gi_rg + gh_rg), n = tanh(gi_n + r gh_n),
    state' = (1 - g) n + g state. Backward per call on (B, 3m) slices for the carried state; d/dW_hh and
    d/db_hh of all T calls in one product of the stacked gate gradients and previous states.
    """

    @staticmethod
    def forward(ctx, gi, state, w_hh, b_hh):  # type: ignore[override]
        t_len, b, m3 = gi.shape
        m = m3 // 3
        out = gi.new_empty(t_len, b, m)
        rg_all = gi.new_empty(t_len, b, 2 * m)
        n_all = gi.new_empty(t_len, b, m)
        ghn_all = gi.new_empty(t_len, b, m)
        h = state
        for t in range(t_len):
            gh = torch.addmm(b_hh, h, w_hh.T)
            rg = torch.sigmoid(torch.add(gi[t, :, : 2 * m], gh[:, : 2 * m], out=rg_all[t]), out=rg_all[t])
            ghn_all[t] = gh[:, 2 * m :]
            n = torch.tanh(torch.addcmul(gi[t, :, 2 * m :], rg[:, :m], gh[:, 2 * m :]), out=n_all[t])
            h = torch.lerp(n, h, rg[:, m:], out=out[t])
        ctx.save_for_backward(state, w_hh, out, rg_all, n_all, ghn_all)
        return out

    @staticmethod
    def backward(ctx, g_out):  # type: ignore[override]
        state, w_hh, out, rg_all, n_all, ghn_all = ctx.saved_tensors
        t_len, b, m = out.shape
        g_gh = out.new_empty(t_len, b, 3 * m)  # d/d gh_t; d/d gi_t equals it but for the n third
        g_pre_n = out.new_empty(t_len, b, m)
        carry = out.new_zeros(b, m)
        for t in range(t_len - 1, -1, -1):
            dh = g_out[t] + carry
            r, g, n = rg_all[t, :, :m], rg_all[t, :, m:], n_all[t]
            prev = out[t - 1] if t > 0 else state
            dpre_n = torch.mul(dh * (1.0 - g), 1.0 - n * n, out=g_pre_n[t])
            torch.mul(dh * (prev - n), g * (1.0 - g), out=g_gh[t, :, m : 2 * m])
            torch.mul(dpre_n * ghn_all[t], r * (1.0 - r), out=g_gh[t, :, :m])
            torch.mul(dpre_n, r, out=g_gh[t, :, 2 * m :])
            carry = torch.addmm(dh * g, g_gh[t], w_hh)
        g_gi = g_gh.clone()
        g_gi[:, :, 2 * m :] = g_pre_n
        prev_all = torch.cat([state[None], out[:-1]]).reshape(t_len * b, m)
        flat = g_gh.reshape(t_len * b, 3 * m)
        return g_gi, carry, flat.T @ prev_all, flat.sum(dim=0)


def gru_sequence(
    gi: torch.Tensor, state: torch.Tensor, w_hh: torch.Tensor, b_hh: torch.Tensor
) -> torch.Tensor:
    """T GRU calls from ``state`` (B, m) on the input halves gi (T, B, 3m) -> all T states (T, B, m)
    (:class:`_GRUSequence`)."""
    return _GRUSequence.apply(gi, state, w_hh, b_hh)


def gru_cell(
    x: torch.Tensor, state: torch.Tensor, w_ih: torch.Tensor, b_ih: torch.Tensor, w_hh: torch.Tensor,
    b_hh: torch.Tensor,
) -> torch.Tensor:  # fmt: skip
    """One torch ``GRUCell`` call on batches: x (B, in), state (B, m) -> (B, m) (:func:`gru_sequence`)."""
    return gru_sequence(torch.addmm(b_ih, x, w_ih.T)[None], state, w_hh, b_hh)[0]


def _p(x: np.ndarray, dtype: torch.dtype) -> nn.Parameter:
    return nn.Parameter(torch.as_tensor(np.asarray(x), dtype=dtype).clone())


def _csr_layout(
    rows: np.ndarray, cols: np.ndarray, n: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(crow (n+1,), col (nnz,), perm (nnz,)) of the n x n CSR matrix with entries (rows[e], cols[e]):
    its values are ``values_in_edge_order[perm]``."""
    perm = np.lexsort((cols, rows))
    crow = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=crow[1:])
    as_long = lambda x: torch.as_tensor(np.ascontiguousarray(x), dtype=torch.long)  # noqa: E731
    return as_long(crow), as_long(cols[perm]), as_long(perm)


class _GraphRecurrence(torch.autograd.Function):
    """T calls of the core h_t = (1 - alpha) h_{t-1} + alpha ReLU(W^T h_{t-1} + ub_t), column layout.

    Inputs: h0 (n, B), ub (n, T, B) = (u B + b)^T of each call, w (nnz,) signed edge values in edge order,
    alpha (n,), model (the :class:`TGraphModel` holding the CSR layouts and ``mn_idx``). Outputs: the
    readout entries h_t[mn_idx] of every call (n_MN, T, B) and the last state h_T (n, B). Backward
    (truncated BPTT through the T calls), per call on (n, B) slices: one CSR product with W for the carried
    state gradient, the drive gradient and the alpha gradient sum dL/dh_t (ReLU(drive_t) - h_{t-1}); then
    d/dw of all calls in one ``sampled_addmm`` of the stacked previous states and drive gradients (n, T B)
    on the support.
    """

    @staticmethod
    def forward(ctx, h0, ub, w, alpha, model):  # type: ignore[override]
        n, t_len, b = ub.shape
        wt = model._csr(model._t_crow, model._t_col, w[model._t_perm])  # W^T: rows = targets
        a = alpha[:, None]
        keep = 1.0 - a
        states = ub.new_empty(n, t_len + 1, b)  # h_0 .. h_T
        states[:, 0] = h0
        relus = ub.new_empty(t_len, n, b)  # ReLU(drive_t)
        h = h0.contiguous()
        for t in range(t_len):
            r = torch.clamp_min(torch.addmm(ub[:, t], wt, h), 0.0, out=relus[t])
            h = (keep * h).addcmul_(a, r)
            states[:, t + 1] = h
        ctx.model = model
        ctx.save_for_backward(w, alpha, states, relus)
        return states[model.mn_idx, 1:], h

    @staticmethod
    def backward(ctx, g_readout, g_last):  # type: ignore[override]
        w, alpha, states, relus = ctx.saved_tensors
        model = ctx.model
        n, t1, b = states.shape
        t_len = t1 - 1
        wm = model._csr(model._w_crow, model._w_col, w[model._w_perm])  # W: rows = sources
        a = alpha[:, None]
        keep = 1.0 - a
        g_drives = states.new_empty(n, t_len, b)
        g_alpha = states.new_zeros(n, b)
        carry = g_last.clone()  # dL/dh_t, t = T .. 1
        for t in range(t_len - 1, -1, -1):
            carry.index_add_(0, model.mn_idx, g_readout[:, t])
            r = relus[t]
            gd = torch.ops.aten.threshold_backward(carry * a, r, 0.0)
            g_drives[:, t] = gd
            g_alpha.addcmul_(carry, r - states[:, t])
            carry = torch.addmm(keep * carry, wm, gd)
        g_w = None
        if ctx.needs_input_grad[2]:
            mask = model._csr(model._w_crow, model._w_col, w.new_zeros(w.shape[0]))
            prev = states[:, :t_len].reshape(n, t_len * b)
            vals = torch.sparse.sampled_addmm(mask, prev, g_drives.view(n, t_len * b).T, beta=0.0).values()
            g_w = torch.empty_like(w).index_copy_(0, model._w_perm, vals)
        return carry, g_drives, g_w, g_alpha.sum(dim=1), None


class TGraphModel(nn.Module):
    """Batched T_graph controller: ``forward(p, depth, beta, h) -> (a, beta_next, h_next, z)``.

    Shapes: p (B, 82), depth (B, 36, 32) or (B, 1152), beta (B, 256), h (B, n) ->
    a (B, 15), beta_next (B, 256), h_next (B, n), z (B, 128). :meth:`forward_sequence` takes T calls.
    """

    def __init__(self, params: Params, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.alpha_lo = float(params.alpha_lo)
        self.alpha_hi = float(params.alpha_hi)
        self.n = params.n
        self.n_beta = params.n_beta
        self.register_buffer("src", torch.as_tensor(params.src, dtype=torch.long).clone())
        self.register_buffer("dst", torch.as_tensor(params.dst, dtype=torch.long).clone())
        self.register_buffer("mn_idx", torch.as_tensor(params.mn_idx, dtype=torch.long).clone())
        src, dst = np.asarray(params.src, np.int64), np.asarray(params.dst, np.int64)
        for tag, (rows, cols) in (("_t", (dst, src)), ("_w", (src, dst))):  # W^T (rows dst) and W (rows src)
            for name, x in zip(("crow", "col", "perm"), _csr_layout(rows, cols, self.n), strict=True):
                self.register_buffer(f"{tag}_{name}", x, persistent=False)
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
    def from_params(cls, params: Params, dtype: torch.dtype = torch.float32) -> TGraphModel:
        """Build a module holding a copy of ``params``."""
        return cls(params, dtype=dtype)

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

    def _csr(self, crow: torch.Tensor, col: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
        return torch.sparse_csr_tensor(crow, col, values, (self.n, self.n), check_invariants=False)

    @torch.no_grad()
    def recurrent_input(self, h: torch.Tensor) -> torch.Tensor:
        """h W for h (B, n) -> (B, n) on the fixed support (the CSR product of the core, no gradient)."""
        wt = self._csr(self._t_crow, self._t_col, self.w_values()[self._t_perm])
        return (wt @ h.T.contiguous()).T

    def project_sequence(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Depth branch and projection of T calls: p (T, B, 82), depth (T, B, 36, 32) / (T, B, 1152) or
        ``None`` (the normalised-zero depth array: the encoder runs once), beta (B, 256) ->
        (beta' (T, B, 256), z (T, B, 128), u (T, B, 64)); see :func:`fly_g1_policy.core.upstream`."""
        t_len, b = p.shape[:2]
        d = p.new_zeros(1, self.E_d.shape[1]) if depth is None else depth.reshape(t_len * b, -1)
        e = torch.tanh(torch.addmm(self.b_E, d, self.E_d.T))
        n_e = e.shape[1]
        gi = e @ self.W_ih[:, :n_e].T + torch.addmm(self.b_ih, p.reshape(t_len * b, -1), self.W_ih[:, n_e:].T)
        betas = gru_sequence(gi.reshape(t_len, b, -1), beta, self.W_hh, self.b_hh)
        z = torch.relu(betas @ self.Q.T + self.b_z)
        return betas, z, torch.cat([p, z], dim=2) @ self.P.T + self.b_P

    def project(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(beta', z, u) of one call (:meth:`project_sequence` with T = 1)."""
        betas, z, u = self.project_sequence(p[None], None if depth is None else depth[None], beta)
        return betas[0], z[0], u[0]

    def forward_sequence(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """T policy calls of B episodes: p (T, B, 82), depth as :meth:`project_sequence`, beta (B, 256),
        h (B, n) -> (a (T, B, 15), beta after the last call (B, 256), h after it (B, n), z (T, B, 128))."""
        t_len, b = p.shape[:2]
        betas, z, u = self.project_sequence(p, depth, beta)
        ub = torch.addmm(self.b[:, None], self.B.T, u.reshape(t_len * b, -1).T).view(self.n, t_len, b)
        readout, h_last = _GraphRecurrence.apply(h.T, ub, self.w_values(), self.alpha(), self)
        a = readout.permute(1, 2, 0) @ self.C.T + self.b_C
        return a, betas[-1], h_last.T, z

    def forward(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """One policy call for a batch; ``depth=None`` is the normalised-zero depth array."""
        a, beta_next, h_next, z = self.forward_sequence(
            p[None], None if depth is None else depth[None], beta, h
        )
        return a[0], beta_next, h_next, z[0]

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

    project_sequence = TGraphModel.project_sequence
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

    def forward_sequence(
        self, p: torch.Tensor, depth: torch.Tensor | None, beta: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """T policy calls of B episodes (shapes as :meth:`TGraphModel.forward_sequence`, h (B, H)): the input
        half of the core GRU and the readout for all T calls at once, the recurrent half per call."""
        t_len, b = p.shape[:2]
        betas, z, u = self.project_sequence(p, depth, beta)
        gi = torch.addmm(self.bc_ih, u.reshape(t_len * b, -1), self.Wc_ih.T).reshape(t_len, b, -1)
        states = gru_sequence(gi, h, self.Wc_hh, self.bc_hh)
        return states @ self.C.T + self.b_C, betas[-1], states[-1], z

    forward = TGraphModel.forward

    def zero_state(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(beta, h) zeros of shapes (batch, 256), (batch, H)."""
        dt, dev = self.C.dtype, self.C.device
        return torch.zeros(batch, self.n_beta, dtype=dt, device=dev), torch.zeros(
            batch, self.n, dtype=dt, device=dev
        )
