"""Runs through both study back ends (headless runner, live ROS graphs reused across episodes): the same
records, and for probed T_graph runs the same probe lines (probes through intervention_node at the same
calls); a SIGTERM stops a ROS study and its graph."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fly_g1_sim.typed_config import load, replace
from fly_g1_study.headless import run_headless
from fly_g1_study.protocol import plan_runs
from fly_g1_study.records import load_episode, read_jsonl

pytestmark = [pytest.mark.ros, pytest.mark.slow]

INIT = "models/t_graph_init.onnx"  # falls in ~1.3 s: a short probed episode that ends inside a block
# Both back ends run the same ONNX Runtime TGraph on bit-identical inputs (trajectories are compared
# exactly below), so the probe Deltas at the same call must be equal, bit for bit.
EXACT = ("success", "terminated", "termination_type", "steps", "forward_displacement", "lateral_displacement")


GROUPS = {
    # two graphs (intact, reset); the second intact episode switches terrain, speed and yaw
    "t_graph": [
        "t_graph-intact-flat-0.3-+0.00",
        "t_graph-intact-rough-0.5-+0.05",
        "t_graph-intact-downhill-0.8-+0.00",
        "t_graph-reset-flat-0.5-+0.00",
    ],
    "reference": ["reference-intact-flat-0.8-+0.05", "reference-intact-upstairs-0.3-+0.00"],
}


@pytest.mark.parametrize("controller", sorted(GROUPS))
def test_headless_and_ros_backends_write_the_same_records(
    ros_env, tmp_path: Path, monkeypatch, controller: str
) -> None:
    """Several runs through one live graph per group (reset between episodes): every row, episode and
    probe line as headless."""
    from fly_g1_study.ros_backend import run_ros

    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    monkeypatch.setenv("FLY_G1_STUDY_DOMAIN", ros_env["ROS_DOMAIN_ID"])
    cfg = load("study")
    cfg = replace(cfg, controllers={**cfg.controllers, "t_graph": INIT})
    runs = [r for r in plan_runs(cfg) if r.run_id in GROUPS[controller]]
    assert len(runs) == len(GROUPS[controller])
    run_headless(runs, tmp_path / "headless", cfg.controllers, 0.5, workers=0, progress=False)
    run_ros(runs, tmp_path / "ros", cfg, progress=False)
    heads = {r["run_id"]: r for r in read_jsonl(tmp_path / "headless" / "results.jsonl")}
    roses = read_jsonl(tmp_path / "ros" / "results.jsonl")
    assert [r["run_id"] for r in roses] == [r.run_id for r in runs]  # plan order
    ph_all = read_jsonl(tmp_path / "headless" / "probes.jsonl")
    pr_all = read_jsonl(tmp_path / "ros" / "probes.jsonl")
    for run, r in zip(runs, roses, strict=True):
        _same_record(tmp_path, run, heads[run.run_id], r, ph_all, pr_all)
    bags = {r["bag"] for r in roses}
    assert len(bags) == len({(r.controller, r.intervention) for r in runs})  # one bag per graph
    assert sorted(r["bag_episode"] for r in roses if r["bag"] == roses[0]["bag"])[:2] == [0, 1]


def _same_record(tmp_path: Path, run, h: dict, r: dict, ph_all: list[dict], pr_all: list[dict]) -> None:
    run_id = run.run_id
    assert (r["backend"], h["backend"]) == ("ros", "headless")
    for key in EXACT:
        assert r[key] == h[key], (run_id, key)
    for key in ("velocity_rmse", "cost_of_transport", "action_smoothness", "yaw_drift"):
        if h[key] is None:
            assert r[key] is None, (run_id, key)
        else:
            assert math.isclose(r[key], h[key], rel_tol=1e-9, abs_tol=1e-12), (run_id, key)
    a = load_episode(tmp_path / "headless" / "episodes" / f"{run_id}.npz")
    b = load_episode(tmp_path / "ros" / "episodes" / f"{run_id}.npz")
    for key in ("q", "qd", "base_pos", "targets", "actuator_force"):
        assert np.array_equal(a[key], b[key]), (run_id, key)
    assert (tmp_path / "ros" / r["bag"] / "metadata.yaml").is_file()

    ph = [p for p in ph_all if p["run_id"] == run_id]
    pr = [p for p in pr_all if p["run_id"] == run_id]
    assert r["probes"] == h["probes"] == len(pr) == len(ph)
    if not run.probe_every:
        assert pr == []
        return
    assert [p["step"] for p in pr] == list(range(0, h["steps"], run.probe_every))  # t_graph_init: 0, 50
    assert h["terminated"]  # ... and it falls inside the second block: the driver stops there
    assert [(p["step"], p["kinds"]) for p in pr] == [(p["step"], p["kinds"]) for p in ph]
    headless = {(p["step"], tuple(p["kinds"])): p["delta"] for p in ph}
    for p in pr:  # the ROS probe against the headless probe of the same call
        assert p["delta"] == headless[(p["step"], tuple(p["kinds"]))], (run_id, p["step"], p["delta"])
    assert all(max(p["delta"]) > 0 for p in ph), ph  # an intervention moved the action at every probe
    assert r["probe_s"] > 0


def _processes_in_domain(domain: str) -> list[str]:
    """Command lines of this user's processes whose environment has ROS_DOMAIN_ID=``domain`` (every
    process of the study's graph inherits it; the test process itself is left out)."""
    import os

    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        if int(pid) == os.getpid():
            continue
        try:
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # gone, or another user's
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() in environ:
            found.append(f"{pid}: {cmdline.strip()}")
    return found


def test_sigterm_stops_a_ros_study_and_its_graph(ros_env, tmp_path: Path) -> None:
    """A study stopped with SIGTERM (e.g. a backgrounded one) exits 130 and leaves no graph process."""
    import signal
    import subprocess
    import time

    out = tmp_path / "ros_study"
    env = dict(ros_env, FLY_G1_STUDY_DOMAIN=ros_env["ROS_DOMAIN_ID"])
    cmd = [
        "fly-g1",
        "study",
        "--backend",
        "ros",
        "--out",
        str(out),
        "--only",
        "reference-intact-flat-0.8-+0.05",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not list((out / "bags").glob("*/*.mcap")):
            time.sleep(0.2)  # the recorder has started: the graph is up
        assert list((out / "bags").glob("*/*.mcap")), "the ROS study did not start a recording"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "the same command resumes" in err
    left = _processes_in_domain(ros_env["ROS_DOMAIN_ID"])
    assert left == [], f"graph processes left running: {left}"
