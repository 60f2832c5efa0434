"""One condition through both study back ends (headless runner, live ROS graph): the same record."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fly_g1_sim.study.headless import run_headless
from fly_g1_sim.study.protocol import load_study_config, plan_runs
from fly_g1_sim.study.records import load_episode, read_jsonl

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RUN = "reference-intact-flat-0.5-+0.00"
EXACT = ("success", "terminated", "termination_type", "steps", "forward_displacement", "lateral_displacement")


def test_headless_and_ros_backends_write_the_same_record(ros_env, tmp_path: Path, monkeypatch) -> None:
    from fly_g1_sim.study.ros_backend import run_ros

    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    monkeypatch.setenv("FLY_G1_STUDY_DOMAIN", ros_env["ROS_DOMAIN_ID"])
    cfg = load_study_config()
    runs = [r for r in plan_runs(cfg) if r.run_id == RUN]
    run_headless(runs, tmp_path / "headless", cfg["controllers"], 0.5, workers=0, progress=False)
    run_ros(runs, tmp_path / "ros", cfg, progress=False)
    (h,) = read_jsonl(tmp_path / "headless" / "results.jsonl")
    (r,) = read_jsonl(tmp_path / "ros" / "results.jsonl")
    assert (r["backend"], h["backend"]) == ("ros", "headless")
    for key in EXACT:
        assert r[key] == h[key], key
    for key in ("velocity_rmse", "cost_of_transport", "action_smoothness", "yaw_drift"):
        assert math.isclose(r[key], h[key], rel_tol=1e-9, abs_tol=1e-12), key
    a = load_episode(tmp_path / "headless" / "episodes" / f"{RUN}.npz")
    b = load_episode(tmp_path / "ros" / "episodes" / f"{RUN}.npz")
    for key in ("q", "qd", "base_pos", "targets", "actuator_force"):
        assert np.array_equal(a[key], b[key]), key
    assert (tmp_path / "ros" / r["bag"] / "metadata.yaml").is_file()
