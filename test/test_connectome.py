"""The connectome: every count the study reports, structure, determinism, and the neuPrint-style loader."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from fly_g1_policy.connectome import (
    Connectome,
    ConnectomeError,
    build_connectome,
    class_counts,
    generate_synthetic,
    group_counts,
    load_neuprint_csv,
)
from fly_g1_policy.schemas import ConnectomeConfig
from fly_g1_sim.typed_config import load, replace


@pytest.fixture(scope="module")
def cfg() -> ConnectomeConfig:
    return load("connectome")


@pytest.fixture(scope="module")
def con(cfg: ConnectomeConfig) -> Connectome:
    return build_connectome(cfg)


def test_entries_classes_regions(con: Connectome) -> None:
    assert con.n == 3609
    assert [int((con.cls == c).sum()) for c in ("DN", "IN", "MN")] == [1286, 2188, 135]
    assert set(con.region[con.cls == "DN"]) == {"BRAIN"}
    assert set(con.region[con.cls != "DN"]) == {"T1"}
    assert int((con.region == "T1").sum()) == 2323
    assert con.mn_indices.shape == (135,)


def test_signs(con: Connectome) -> None:
    assert [int((con.sign == s).sum()) for s in (1, -1, 0)] == [1979, 1544, 86]
    assert con.unsigned_rule == 1
    assert np.array_equal(con.dale_sign[con.sign == 0], np.ones(86))


def test_groups_within_one_class(con: Connectome) -> None:
    assert len(con.group_names) == 37
    for g in con.group_names:
        assert len(set(con.cls[con.group == g])) == 1
    assert all(g.startswith("syn_") for g in con.group_names)


def test_support_counts(con: Connectome) -> None:
    assert con.nnz == 101263
    assert round(100 * con.nnz / con.n**2, 3) == 0.777
    assert int((con.src == con.dst).sum()) == 2
    unsigned = np.flatnonzero(con.sign == 0)
    assert int(np.isin(con.src, unsigned).sum()) == 1452
    assert np.all(con.weight >= 5)
    con.validate()


def test_block_counts_match_config_and_sum(con: Connectome, cfg: ConnectomeConfig) -> None:
    n_ab = class_counts(con)
    blocks = cfg.synthetic.blocks
    assert n_ab.tolist() == [[blocks[a][b] for b in ("DN", "IN", "MN")] for a in ("DN", "IN", "MN")]
    g = group_counts(con)
    assert g.shape == (37, 37)
    assert int(n_ab.sum()) == int(g.sum()) == con.nnz


def test_soma_brain_above_t1(con: Connectome) -> None:
    assert con.soma.shape == (3609, 3)
    assert con.soma[con.region == "BRAIN", 2].min() > con.soma[con.region == "T1", 2].max()


def test_heavy_tailed_degrees_and_locality(con: Connectome) -> None:
    out_deg = np.bincount(con.src, minlength=con.n)
    assert out_deg.max() > 8 * out_deg.mean()
    assert out_deg.std() / out_deg.mean() > 0.8
    ins = con.indices("IN")
    m = np.isin(con.src, ins) & np.isin(con.dst, ins)
    d_edge = np.linalg.norm(con.soma[con.src[m]] - con.soma[con.dst[m]], axis=1).mean()
    rng = np.random.default_rng(0)
    a, b = rng.choice(ins, 5000), rng.choice(ins, 5000)
    d_rand = np.linalg.norm(con.soma[a] - con.soma[b], axis=1).mean()
    assert d_edge < 0.8 * d_rand


def test_deterministic_by_seed(con: Connectome, cfg: ConnectomeConfig) -> None:
    again = generate_synthetic(cfg)
    assert again.edge_hash() == con.edge_hash()
    assert np.array_equal(again.weight, con.weight) and np.array_equal(again.sign, con.sign)
    other = replace(cfg, synthetic=replace(cfg.synthetic, seed=cfg.synthetic.seed + 1))
    changed = generate_synthetic(other)
    assert changed.edge_hash() != con.edge_hash()
    assert changed.nnz == con.nnz
    assert con.provenance["source"] == "synthetic" and con.provenance["seed"] == cfg.synthetic.seed
    assert len(con.provenance["config_hash"]) == 64


def _write(path: Path, header: list[str], rows: list[list]) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def test_neuprint_loader_on_fixture(tmp_path: Path, cfg: ConnectomeConfig) -> None:
    neurons = _write(
        tmp_path / "neurons.csv",
        ["bodyId", "superclass", "group", "somaX", "somaY", "somaZ", "somaNeuromere", "consensusNt"],
        [
            [10, "vnc_motor", "tibia_flexor", 1, 2, -50, "T1", "acetylcholine"],
            [20, "descending_neuron", "DNg11", 0, 0, 400, "", "gaba"],
            [30, "vnc_intrinsic", "09A", 5, 5, -60, "T1", "glutamate"],
            [31, "vnc_intrinsic", "", 6, 5, -61, "T1", "unclear"],
            [40, "vnc_intrinsic", "09A", 7, 5, -90, "T2", "acetylcholine"],  # wrong neuromere
            [50, "sensory", "x", 0, 0, 0, "T1", "acetylcholine"],  # class not selected
        ],
    )
    edges = _write(
        tmp_path / "edges.csv",
        ["body_pre", "body_post", "weight", "roi"],
        [
            [20, 30, 3, "a"],
            [20, 30, 4, "b"],  # summed over ROIs: 7 >= 5 kept
            [30, 10, 4, "a"],  # below threshold: dropped
            [31, 10, 9, "a"],
            [30, 40, 50, "a"],  # post not selected
            [10, 10, 6, "a"],  # self-connection
        ],
    )
    con = load_neuprint_csv(neurons, edges, cfg)
    assert con.ids.tolist() == [20, 30, 31, 10]  # DN, IN (group order), MN
    assert con.cls.tolist() == ["DN", "IN", "IN", "MN"]
    assert con.region.tolist() == ["BRAIN", "T1", "T1", "T1"]
    assert con.sign.tolist() == [-1, -1, 0, 1]
    assert con.group.tolist() == ["DNg11", "09A", "IN_unassigned", "tibia_flexor"]
    pairs = {
        (int(con.ids[s]), int(con.ids[d])): w for s, d, w in zip(con.src, con.dst, con.weight, strict=True)
    }
    assert pairs == {(20, 30): 7.0, (31, 10): 9.0, (10, 10): 6.0}
    assert class_counts(con).sum() == con.nnz == 3
    assert con.provenance["source"] == "neuprint_csv" and len(con.provenance["edges_sha256"]) == 64
    with pytest.raises(ConnectomeError, match="not found"):
        load_neuprint_csv(tmp_path / "missing.csv", edges, cfg)
