"""Resource-matched control cores: the connectome-shaped support against graphs of the same resources.

The study names what its claim lacks: "separately trained, resource-matched controls and scale comparisons".
Each control here is a :class:`~fly_g1_policy.connectome.Connectome` built from the connectome-shaped one,
so that every arm runs through the same core, model, ONNX export and study:

* ``connectome``: the support itself.
* ``random_ei``: the same states (classes, groups, somata, signs), and per (source class, source sign,
  target class) the same number of non-zeros, drawn uniformly without replacement (Erdos-Renyi within each
  block; off-diagonal pairs, plus as many self-loops as the block had, on states drawn uniformly). So the
  class-pair counts and the excitatory / inhibitory / unspecified edge fractions are exact; the synapse-count
  magnitudes are the original ones in a random order.
* ``rewired``: a degree-preserving rewire (Maslov-Sneppen swaps of edge targets): every state keeps its in-
  and out-degree and its sign, so the out-edge signs are exact; targets are shuffled across classes, no
  self-loop or duplicate edge is created.
* ``no_recurrence``: W = 0 (no non-zero), the floor.
* ``subsampled``: a random ``fraction`` of each class's states (at least one) and the edges among them
  (the induced subgraph): same densities, fewer states.

:data:`CONTROLS` maps each name to its builder ``(connectome, seed, **options) -> Connectome``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from fly_g1_policy.connectome import CLASS_ORDER, Connectome, ConnectomeError


def _sorted(con: Connectome, src: np.ndarray, dst: np.ndarray, weight: np.ndarray, name: str,
            **extra: Any) -> Connectome:  # fmt: skip
    order = np.lexsort((dst, src))
    prov = {**con.provenance, "control": name, **extra}
    out = dataclasses.replace(con, src=src[order].astype(np.int64), dst=dst[order].astype(np.int64),
                              weight=weight[order], provenance=prov)  # fmt: skip
    out.validate()
    return out


def connectome(con: Connectome, seed: int = 0) -> Connectome:
    """The connectome-shaped support itself (the reference arm)."""
    return _sorted(con, con.src, con.dst, con.weight, "connectome")


def random_ei(con: Connectome, seed: int = 0) -> Connectome:
    """Uniform edges within each (source class, source sign, target class) block of the original counts."""
    rng = np.random.default_rng([int(seed), 1])
    n = con.n
    src_l, dst_l = [], []
    for a in CLASS_ORDER:
        for s in (-1, 0, 1):
            rows = np.flatnonzero((con.cls == a) & (con.sign == s))
            for b in CLASS_ORDER:
                cols = np.flatnonzero(con.cls == b)
                mine = np.isin(con.src, rows) & np.isin(con.dst, cols)
                k = int(mine.sum())
                if k == 0:
                    continue
                loops = int(np.sum(mine & (con.src == con.dst)))
                diagonal = np.intersect1d(rows, cols) if a == b else np.empty(0, np.int64)
                total = rows.size * cols.size
                if k - loops > total - diagonal.size:
                    raise ConnectomeError(f"block {a}{s:+d}->{b} cannot hold {k - loops} edges")
                # uniform without replacement over all pairs, then the first k - loops off the diagonal
                flat = rng.choice(total, size=min(total, k - loops + diagonal.size), replace=False)
                r, c = rows[flat // cols.size], cols[flat % cols.size]
                off = r != c
                drawn = (r[off] * n + c[off])[: k - loops]
                src_l.append(drawn // n)
                dst_l.append(drawn % n)
                if loops:
                    self_states = rng.choice(diagonal, size=loops, replace=False)
                    src_l.append(self_states)
                    dst_l.append(self_states)
    src, dst = np.concatenate(src_l), np.concatenate(dst_l)
    if src.size != con.nnz:
        raise ConnectomeError(f"random_ei drew {src.size} edges for {con.nnz}")
    return _sorted(con, src, dst, rng.permutation(con.weight), "random_ei", control_seed=int(seed))


def rewired(con: Connectome, seed: int = 0, swaps_per_edge: float = 10.0) -> Connectome:
    """Degree-preserving rewire: rounds of disjoint random edge pairs (a->b, c->d) -> (a->d, c->b), each
    swap kept only if it creates no self-loop and no edge that exists or is created twice."""
    rng = np.random.default_rng([int(seed), 2])
    n, m = con.n, con.nnz
    src, dst = con.src.copy(), con.dst.copy()
    accepted, target = 0, int(swaps_per_edge * m)
    rounds = 0
    while accepted < target:
        rounds += 1
        if rounds > 100 * max(1.0, swaps_per_edge):
            raise ConnectomeError(f"rewire stalled after {accepted} of {target} swaps")
        perm = rng.permutation(m)
        i, j = perm[0 : m // 2 * 2 : 2], perm[1 : m // 2 * 2 : 2]
        new_i, new_j = src[i] * n + dst[j], src[j] * n + dst[i]
        keys = np.sort(src * n + dst)
        ok = (src[i] != dst[j]) & (src[j] != dst[i]) & (dst[i] != dst[j])
        ok &= ~np.isin(new_i, keys) & ~np.isin(new_j, keys)
        both = np.concatenate([new_i[ok], new_j[ok]])
        uniq, count = np.unique(both, return_counts=True)
        dup = uniq[count > 1]
        ok[ok] &= ~np.isin(new_i[ok], dup) & ~np.isin(new_j[ok], dup)
        di, dj = dst[i[ok]].copy(), dst[j[ok]].copy()
        dst[i[ok]], dst[j[ok]] = dj, di
        accepted += int(ok.sum())
    return _sorted(con, src, dst, con.weight, "rewired", control_seed=int(seed), swaps=accepted)


def no_recurrence(con: Connectome, seed: int = 0) -> Connectome:
    """W = 0: no non-zero at all."""
    empty = np.empty(0, np.int64)
    return _sorted(con, empty, empty, np.empty(0), "no_recurrence")


def subsampled(con: Connectome, seed: int = 0, fraction: float = 0.5) -> Connectome:
    """A random ``fraction`` of each class's states (rounded, at least one) and the edges among them."""
    if not 0.0 < fraction <= 1.0:
        raise ConnectomeError(f"subsample fraction must be in (0, 1], got {fraction}")
    rng = np.random.default_rng([int(seed), 3])
    keep = np.concatenate([
        np.sort(rng.choice(idx, size=max(1, round(fraction * idx.size)), replace=False))
        for idx in (np.flatnonzero(con.cls == c) for c in CLASS_ORDER) if idx.size
    ])  # fmt: skip
    new = np.full(con.n, -1, np.int64)
    new[keep] = np.arange(keep.size)
    inside = (new[con.src] >= 0) & (new[con.dst] >= 0)
    sub = dataclasses.replace(
        con, ids=con.ids[keep], cls=con.cls[keep], region=con.region[keep], group=con.group[keep],
        soma=con.soma[keep], sign=con.sign[keep],
    )  # fmt: skip
    return _sorted(sub, new[con.src[inside]], new[con.dst[inside]], con.weight[inside], "subsampled",
                   control_seed=int(seed), fraction=float(fraction))  # fmt: skip


CONTROLS: dict[str, Callable[..., Connectome]] = {
    "connectome": connectome,
    "random_ei": random_ei,
    "rewired": rewired,
    "no_recurrence": no_recurrence,
    "subsampled": subsampled,
}
"""Control name -> builder ``(connectome, seed, **options) -> Connectome``."""


def make_control(con: Connectome, name: str, seed: int = 0, **options: Any) -> Connectome:
    """The control ``name`` of ``con`` (ConnectomeError naming the known controls if unknown)."""
    if name not in CONTROLS:
        raise ConnectomeError(f"unknown control '{name}' (known: {sorted(CONTROLS)})")
    return CONTROLS[name](con, seed, **options)
