"""Weight averaging of T_graph checkpoints keeps the core valid and is the mean of its inputs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fly_g1_policy.checkpoint import CheckpointError, load_checkpoint
from fly_g1_policy.train.average import average_checkpoints, average_params
from fly_g1_sim.config import repo_root

SHIPPED = repo_root() / "models" / "t_graph.onnx"


def test_the_average_of_a_checkpoint_with_itself_acts_as_it_does(tmp_path: Path) -> None:
    out = average_checkpoints([SHIPPED, SHIPPED], tmp_path / "avg.onnx")
    a, b = load_checkpoint(SHIPPED), load_checkpoint(out)
    rng = np.random.default_rng(0)
    p, beta, h = rng.normal(size=82), np.zeros(a.input_shapes["beta"]), rng.uniform(0, 0.5, a.params.n)
    for x, y in zip(a.run(p, None, beta, h), b.run(p, None, beta, h), strict=True):
        np.testing.assert_array_equal(x, y)
    assert [e["sha256"] for e in b.metadata["provenance"]["averaged_from"]] == [a.sha256, a.sha256]


def test_averaged_arrays_are_the_mean_and_the_support_is_kept() -> None:
    p = load_checkpoint(SHIPPED).params
    q = dataclasses.replace(p, w_mag=3.0 * p.w_mag, P=p.P + 1.0)
    avg = average_params([p, q])
    np.testing.assert_allclose(avg.w_mag, 2.0 * p.w_mag)
    np.testing.assert_allclose(avg.P, p.P + 0.5)
    assert np.array_equal(avg.src, p.src) and np.array_equal(avg.dale, p.dale)


def test_checkpoints_of_different_cores_are_refused() -> None:
    p = load_checkpoint(SHIPPED).params
    other = dataclasses.replace(p, dale=-p.dale)
    with pytest.raises(CheckpointError, match="dale"):
        average_params([p, other])
