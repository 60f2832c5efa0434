"""The recurrent core's connectome: labels, groups, somata, signs and the fixed support of W.

One :class:`Connectome` object serves every consumer (core, model, checkpoint, figures). It is built either by
a seeded synthetic generator that reproduces the counts the study reports for the deployed core (paper,
"Core organization and resource context") or from a neuPrint-style CSV export (methods.md). Every number lives
in ``config/connectome.yaml``.

Conventions: entries are ordered by class (DN, IN, MN), then group, then id. The support is an edge list
``src -> dst`` (presynaptic row -> postsynaptic column of W, eq. graph-support), sorted by ``(src, dst)``.
"""

from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_policy.schemas import ConnectomeConfig, Selection
from fly_g1_sim.config import repo_root
from fly_g1_sim.typed_config import load, to_dict

CLASS_ORDER: tuple[str, ...] = ("DN", "IN", "MN")


class ConnectomeError(RuntimeError):
    """A connectome source is missing, malformed or inconsistent with its configuration."""


@dataclass
class Connectome:
    """Annotated recurrent support of the core.

    Attributes:
        ids: (n,) int64 entry ids (body ids for real data, 0..n-1 for synthetic).
        cls: (n,) str class label per entry: ``DN``, ``IN`` or ``MN``.
        region: (n,) str region label per entry (``BRAIN`` or a neuromere such as ``T1``).
        group: (n,) str visualisation group per entry (each group lies within one class).
        soma: (n, 3) float64 soma coordinates x, y, z (um-like units; brain above VNC).
        sign: (n,) int8 annotation sign: +1 excitatory, -1 inhibitory, 0 unspecified.
        src: (nnz,) int64 presynaptic (row) index of each non-zero of W.
        dst: (nnz,) int64 postsynaptic (column) index of each non-zero of W.
        weight: (nnz,) float64 synapse-count-like magnitude (> 0) of each non-zero.
        unsigned_rule: sign given to the weights of rows with annotation 0 (+1 or -1).
        provenance: source description (``source``, seed, config hash, file hashes).
    """

    ids: np.ndarray
    cls: np.ndarray
    region: np.ndarray
    group: np.ndarray
    soma: np.ndarray
    sign: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    weight: np.ndarray
    unsigned_rule: int = 1
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of core entries (states)."""
        return int(self.ids.shape[0])

    @property
    def nnz(self) -> int:
        """Number of non-zeros of W."""
        return int(self.src.shape[0])

    @property
    def dale_sign(self) -> np.ndarray:
        """(n,) float64 row sign D of W = D |w|: the annotation, 0 replaced by the unsigned rule."""
        d = self.sign.astype(np.float64)
        d[d == 0] = float(self.unsigned_rule)
        return d

    @property
    def class_names(self) -> list[str]:
        """Class labels in entry order (only those present)."""
        return [c for c in CLASS_ORDER if np.any(self.cls == c)]

    @property
    def group_names(self) -> list[str]:
        """Group labels in order of first appearance (entries are sorted by class, then group)."""
        _, first = np.unique(self.group, return_index=True)
        return [str(self.group[i]) for i in sorted(first)]

    def class_index(self) -> np.ndarray:
        """(n,) int64 index into :attr:`class_names` per entry."""
        return _label_index(self.cls, self.class_names)

    def group_index(self) -> np.ndarray:
        """(n,) int64 index into :attr:`group_names` per entry."""
        return _label_index(self.group, self.group_names)

    def indices(self, cls: str) -> np.ndarray:
        """(k,) int64 indices of the entries of one class, ascending."""
        return np.flatnonzero(self.cls == cls).astype(np.int64)

    @property
    def mn_indices(self) -> np.ndarray:
        """(135,) int64 indices of the MN-labelled entries (the readout selection S_M)."""
        return self.indices("MN")

    def edge_hash(self) -> str:
        """sha256 of the support (src, dst as little-endian int64), independent of magnitudes."""
        h = hashlib.sha256()
        h.update(self.src.astype("<i8").tobytes())
        h.update(self.dst.astype("<i8").tobytes())
        return h.hexdigest()

    def validate(self) -> None:
        """Raise ConnectomeError unless shapes, ranges, ordering and uniqueness of the support hold."""
        n = self.n
        for name in ("cls", "region", "group", "sign"):
            if getattr(self, name).shape != (n,):
                raise ConnectomeError(f"{name} has shape {getattr(self, name).shape}, expected ({n},)")
        if self.soma.shape != (n, 3):
            raise ConnectomeError(f"soma has shape {self.soma.shape}, expected ({n}, 3)")
        if not (self.src.shape == self.dst.shape == self.weight.shape):
            raise ConnectomeError("src, dst and weight must have the same length")
        if self.nnz and (
            self.src.min() < 0 or self.dst.min() < 0 or max(self.src.max(), self.dst.max()) >= n
        ):
            raise ConnectomeError("edge index out of range")
        if np.any(self.weight <= 0):
            raise ConnectomeError("edge magnitudes must be > 0")
        key = self.src * n + self.dst
        if np.any(np.diff(key) <= 0):
            raise ConnectomeError("edges must be unique and sorted by (src, dst)")
        if not set(np.unique(self.sign).tolist()) <= {-1, 0, 1}:
            raise ConnectomeError("signs must be in {-1, 0, +1}")
        if self.unsigned_rule not in (-1, 1):
            raise ConnectomeError("unsigned_rule must be +1 or -1")


def _label_index(labels: np.ndarray, names: list[str]) -> np.ndarray:
    lookup = {name: i for i, name in enumerate(names)}
    return np.fromiter((lookup[str(x)] for x in labels), dtype=np.int64, count=labels.shape[0])


def block_counts(connectome: Connectome, labels: np.ndarray, k: int) -> np.ndarray:
    """Counts N_ab of non-zeros from label a (source) to label b (target), eq. graph-support.

    Args:
        connectome: the support.
        labels: (n,) int label index per entry in [0, k).
    Returns:
        (k, k) int64 counts; they sum to nnz.
    """
    flat = labels[connectome.src] * k + labels[connectome.dst]
    return np.bincount(flat, minlength=k * k).reshape(k, k).astype(np.int64)


def class_counts(connectome: Connectome) -> np.ndarray:
    """(3, 3) class-by-class counts N_ab in :attr:`Connectome.class_names` order (sum = nnz)."""
    return block_counts(connectome, connectome.class_index(), len(connectome.class_names))


def group_counts(connectome: Connectome) -> np.ndarray:
    """(G, G) group-by-group counts N_ab in :attr:`Connectome.group_names` order (37 x 37; sum = nnz)."""
    return block_counts(connectome, connectome.group_index(), len(connectome.group_names))


def config_hash(cfg: dict[str, Any]) -> str:
    """sha256 of a configuration mapping serialised as canonical JSON."""
    return hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()


def _sections_hash(cfg: ConnectomeConfig, keys: tuple[str, ...]) -> str:
    """:func:`config_hash` of the config's ``keys`` sections, as plain mappings."""
    return config_hash({k: to_dict(getattr(cfg, k)) for k in keys})


def _unsigned_rule(cfg: ConnectomeConfig) -> int:
    rule = cfg.unsigned_rule
    if rule == "excitatory":
        return 1
    if rule == "inhibitory":
        return -1
    raise ConnectomeError(f"unsigned_rule must be 'excitatory' or 'inhibitory', got {rule!r}")


def build_connectome(cfg: ConnectomeConfig | None = None) -> Connectome:
    """Build the connectome named by ``cfg.source`` (default: ``config/connectome.yaml``)."""
    cfg = load("connectome") if cfg is None else cfg
    source = cfg.source
    if source == "synthetic":
        return generate_synthetic(cfg)
    if source == "neuprint_csv":
        sub = cfg.neuprint_csv
        if not sub.neurons_csv or not sub.edges_csv:
            raise ConnectomeError("source neuprint_csv needs neuprint_csv.neurons_csv and .edges_csv")
        return load_neuprint_csv(_resolve(sub.neurons_csv), _resolve(sub.edges_csv), cfg)
    raise ConnectomeError(f"unknown connectome source {source!r}")


def _resolve(path: str | Path) -> Path:
    p = Path(path)
    return p if p.is_absolute() else repo_root() / p


# ----------------------------------------------------------------------------------------------------------
# Synthetic generator
# ----------------------------------------------------------------------------------------------------------


def _largest_remainder(shares: np.ndarray, total: int, cap: np.ndarray | None = None) -> np.ndarray:
    """Integers proportional to ``shares`` that sum exactly to ``total`` (respecting ``cap`` if given)."""
    shares = np.asarray(shares, dtype=np.float64)
    raw = shares / shares.sum() * total
    out = np.floor(raw).astype(np.int64)
    cap = np.full(out.shape, np.iinfo(np.int64).max) if cap is None else np.asarray(cap, dtype=np.int64)
    out = np.minimum(out, cap)
    order = np.argsort(-(raw - np.floor(raw)), kind="stable")
    i = 0
    while out.sum() < total:
        j = order[i % len(order)]
        if out[j] < cap[j]:
            out[j] += 1
        i += 1
        if i > 10 * len(order) + total:
            raise ConnectomeError("cannot distribute counts within capacities")
    return out


def _group_sizes(rng: np.random.Generator, n: int, k: int, min_size: int, conc: float) -> np.ndarray:
    if k * min_size > n:
        raise ConnectomeError(f"{k} groups of at least {min_size} do not fit in {n} entries")
    props = rng.dirichlet(np.full(k, conc))
    return min_size + _largest_remainder(props, n - k * min_size)


def _sample_pairs(
    rng: np.random.Generator,
    rows: np.ndarray,
    cols: np.ndarray,
    k: int,
    log_out: np.ndarray,
    log_in: np.ndarray,
    soma: np.ndarray,
    length: float,
    exclude_diagonal: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Draw k distinct (row, col) pairs with probability proportional to out*in*exp(-dist/length).

    Uses Gumbel top-k (weighted sampling without replacement) over the whole sub-block.
    """
    if k == 0:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    xr, xc = soma[rows], soma[cols]
    d2 = (xr**2).sum(1)[:, None] + (xc**2).sum(1)[None, :] - 2.0 * xr @ xc.T
    score = log_out[rows][:, None] + log_in[cols][None, :] - np.sqrt(np.maximum(d2, 0.0)) / length
    score -= np.log(-np.log(rng.random(score.shape)))
    if exclude_diagonal:
        score[rows[:, None] == cols[None, :]] = -np.inf
    flat = score.ravel()
    if k > np.isfinite(flat).sum():
        raise ConnectomeError(f"block of {flat.size} pairs cannot hold {k} edges")
    top = np.argpartition(-flat, k - 1)[:k]
    r, c = np.divmod(top, cols.shape[0])
    return rows[r], cols[c]


def generate_synthetic(cfg: ConnectomeConfig) -> Connectome:
    """Seeded synthetic connectome reproducing the study's counts exactly (see ``config/connectome.yaml``).

    Structure: exact class-to-class block counts; heavy-tailed (log-normal) out/in propensities; spatial
    locality ``exp(-d/length)`` from soma distances within each block; exact unsigned-row and diagonal counts.
    """
    syn = cfg.synthetic
    order = list(cfg.class_order)
    rng = np.random.default_rng(int(syn.seed))
    gsz = syn.group_size

    cls_l, reg_l, grp_l, sign_l, soma_l = [], [], [], [], []
    for c in order:
        cc = syn.classes[c]
        n_c = int(cc.count)
        s = cc.signs
        if s.pos + s.neg + s.unspecified != n_c:
            raise ConnectomeError(f"sign counts of class {c} do not sum to {n_c}")
        names = list(cc.groups)
        sizes = _group_sizes(rng, n_c, len(names), int(gsz.min), float(gsz.dirichlet))
        centre = np.asarray(cc.soma_center, float)
        for name, size in zip(names, sizes, strict=True):
            side = rng.choice([-1.0, 1.0])
            centroid = centre + rng.normal(0.0, cc.soma_spread)
            centroid[0] = side * abs(centroid[0])
            pos = centroid + rng.normal(0.0, cc.group_spread, size=(size, 3))
            pos[:, 2] = np.clip(pos[:, 2], *cc.z_clip)
            soma_l.append(pos)
            grp_l += [name] * int(size)
        signs = np.array([1] * s.pos + [-1] * s.neg + [0] * s.unspecified, dtype=np.int8)
        sign_l.append(rng.permutation(signs))
        cls_l += [c] * n_c
        reg_l += [cc.region] * n_c

    cls = np.array(cls_l)
    sign = np.concatenate(sign_l)
    soma = np.concatenate(soma_l)
    n = cls.shape[0]
    log_out = rng.normal(0.0, float(syn.out_propensity_sigma), n)
    log_in = rng.normal(0.0, float(syn.in_propensity_sigma), n)

    idx = {c: np.flatnonzero(cls == c) for c in order}
    unsigned = {c: idx[c][sign[idx[c]] == 0] for c in order}
    signed = {c: idx[c][sign[idx[c]] != 0] for c in order}
    blocks = [(a, b) for a in order for b in order]
    n_ab = np.array([int(syn.blocks[a][b]) for a, b in blocks])
    if n_ab.sum() != int(syn.total_nnz):
        raise ConnectomeError(f"block counts sum to {n_ab.sum()}, not total_nnz {syn.total_nnz}")

    # Unsigned-row quota per block, in proportion to the block's expected share.
    share = np.array([n_ab[i] * len(unsigned[a]) / len(idx[a]) for i, (a, _) in enumerate(blocks)])
    cap = np.array([len(unsigned[a]) * len(idx[b]) for a, b in blocks])
    u_ab = _largest_remainder(share, int(syn.unsigned_rows_nnz), cap) if share.sum() > 0 else share * 0

    diag_cls, n_diag = syn.diagonal.class_, int(syn.diagonal.count)
    src_l, dst_l = [], []
    for i, (a, b) in enumerate(blocks):
        length = float(syn.locality_length[a][b])
        same = a == b
        n_self = n_diag if (same and a == diag_cls) else 0
        for rows, k in ((unsigned[a], int(u_ab[i])), (signed[a], int(n_ab[i] - u_ab[i]) - n_self)):
            r, c = _sample_pairs(rng, rows, idx[b], k, log_out, log_in, soma, length, same)
            src_l.append(r)
            dst_l.append(c)
        if n_self:
            loops = rng.choice(signed[a], size=n_self, replace=False)
            src_l.append(loops)
            dst_l.append(loops)

    src = np.concatenate(src_l).astype(np.int64)
    dst = np.concatenate(dst_l).astype(np.int64)
    perm = np.lexsort((dst, src))
    src, dst = src[perm], dst[perm]
    w = syn.weight
    weight = float(w.threshold) + np.floor(
        np.exp(rng.normal(float(w.lognormal_mu), float(w.lognormal_sigma), src.shape[0]))
    )
    con = Connectome(
        ids=np.arange(n, dtype=np.int64),
        cls=cls,
        region=np.array(reg_l),
        group=np.array(grp_l),
        soma=soma,
        sign=sign,
        src=src,
        dst=dst,
        weight=weight,
        unsigned_rule=_unsigned_rule(cfg),
        provenance={
            "source": "synthetic",
            "seed": int(syn.seed),
            "config_hash": _sections_hash(cfg, ("synthetic", "unsigned_rule", "class_order")),
            "labels": "synthetic (group names carry the syn_ prefix)",
        },
    )
    con.validate()
    return con


# ----------------------------------------------------------------------------------------------------------
# neuPrint-style CSV export
# ----------------------------------------------------------------------------------------------------------


def _read_csv(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        raise ConnectomeError(f"CSV file not found: {path}")
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _require(row: dict[str, str], col: str | None, path: Path) -> str:
    if col is None or col not in row:
        raise ConnectomeError(f"{path}: missing column {col!r}")
    return row[col]


def _float(s: str) -> float:
    try:
        return float(s)
    except (TypeError, ValueError):
        return float("nan")


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def load_neuprint_csv(neurons_csv: Path, edges_csv: Path, cfg: ConnectomeConfig) -> Connectome:
    """Load a neuPrint-style export: a neurons table and an edge table (pre, post, weight).

    Selection: superclass -> class via ``class_map``; per class, keep the listed neuromeres. Edges between
    selected entries are summed over duplicate (pre, post) rows (per-ROI adjacencies) and kept when the
    summed weight reaches ``weight_threshold`` (w5). Signs come from an explicit sign column or from the
    transmitter (acetylcholine +1, GABA -1, glutamate -1, otherwise 0).
    """
    sub = cfg.neuprint_csv
    col = sub.columns
    ecol = sub.edge_columns
    order = list(cfg.class_order)
    tsign = {str(k).lower(): int(v) for k, v in sub.transmitter_sign.items()}
    neurons_csv, edges_csv = Path(neurons_csv), Path(edges_csv)

    recs = []
    for row in _read_csv(neurons_csv):
        c = sub.class_map.get(_require(row, col.class_, neurons_csv))
        if c is None:
            continue
        rule = sub.selection.get(c, Selection())
        neuromere = row.get(col.neuromere or "", "") or ""
        allowed = rule.neuromeres
        if allowed is not None and neuromere not in allowed:
            continue
        if col.soma:
            xyz = [_float(v) for v in _require(row, col.soma, neurons_csv).strip("[]() ").split(",")]
            xyz = (xyz + [float("nan")] * 3)[:3]
        else:
            xyz = [_float(_require(row, getattr(col, k), neurons_csv)) for k in ("x", "y", "z")]
        if col.sign:
            s = int(float(_require(row, col.sign, neurons_csv) or 0))
        elif col.transmitter:
            s = tsign.get(_require(row, col.transmitter, neurons_csv).strip().lower(), 0)
        else:
            s = 0
        group = (row.get(col.group or "", "") or "").strip() or f"{c}_{sub.missing_group}"
        recs.append(
            (
                order.index(c),
                group,
                int(_require(row, col.id, neurons_csv)),
                c,
                rule.region or neuromere,
                xyz,
                int(np.sign(s)),
            )
        )
    if not recs:
        raise ConnectomeError(f"{neurons_csv}: no neuron passes the selection")
    # class order, then group in order of first appearance within the class, then id
    first_seen: dict[tuple[int, str], int] = {}
    for r in recs:
        first_seen.setdefault((r[0], r[1]), len(first_seen))
    recs.sort(key=lambda r: (r[0], first_seen[(r[0], r[1])], r[2]))
    ids = np.array([r[2] for r in recs], dtype=np.int64)
    if np.unique(ids).shape[0] != ids.shape[0]:
        raise ConnectomeError(f"{neurons_csv}: duplicate neuron ids")
    pos = {int(i): k for k, i in enumerate(ids)}

    n = ids.shape[0]
    acc: dict[int, float] = {}
    for row in _read_csv(edges_csv):
        i = pos.get(int(_require(row, ecol.pre, edges_csv)))
        j = pos.get(int(_require(row, ecol.post, edges_csv)))
        if i is None or j is None:
            continue
        key = i * n + j
        w = float(_require(row, ecol.weight, edges_csv))
        acc[key] = acc.get(key, 0.0) + w if sub.sum_duplicate_edges else max(acc.get(key, 0.0), w)
    keys = np.array(sorted(k for k, w in acc.items() if w >= float(sub.weight_threshold)), dtype=np.int64)
    weight = np.array([acc[int(k)] for k in keys], dtype=np.float64)
    con = Connectome(
        ids=ids,
        cls=np.array([r[3] for r in recs]),
        region=np.array([r[4] for r in recs]),
        group=np.array([r[1] for r in recs]),
        soma=np.array([r[5] for r in recs], dtype=np.float64),
        sign=np.array([r[6] for r in recs], dtype=np.int8),
        src=keys // n,
        dst=keys % n,
        weight=weight,
        unsigned_rule=_unsigned_rule(cfg),
        provenance={
            "source": "neuprint_csv",
            "neurons_csv": str(neurons_csv),
            "edges_csv": str(edges_csv),
            "neurons_sha256": _file_sha256(neurons_csv),
            "edges_sha256": _file_sha256(edges_csv),
            "weight_threshold": float(sub.weight_threshold),
            "config_hash": _sections_hash(cfg, ("neuprint_csv", "unsigned_rule")),
        },
    )
    con.validate()
    return con
