"""The study protocol runner (headless back end) and its record format."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fly_g1_sim import typed_config
from fly_g1_sim.config import ConfigError
from fly_g1_study.headless import run_headless
from fly_g1_study.metrics import action_smoothness, cost_of_transport, yaw_drift
from fly_g1_study.protocol import build_protocol, plan_runs, write_protocol
from fly_g1_study.records import ARRAY_FIELDS, CORE_FIELDS, ROW_FIELDS, load_episode, read_jsonl
from fly_g1_study.schemas import StudyConfig

INIT = "models/t_graph_init.onnx"  # falls in ~1.3 s: short, fast episodes


@pytest.fixture(scope="module")
def cfg() -> StudyConfig:
    c = typed_config.load("study")
    return typed_config.replace(c, controllers={**c.controllers, "t_graph": INIT})


def test_plan_has_the_studys_runs_and_probe_states(cfg: StudyConfig) -> None:
    runs = plan_runs(cfg)
    count = {}
    for r in runs:
        count[(r.controller, r.intervention)] = count.get((r.controller, r.intervention), 0) + 1
    assert count == {("t_graph", "intact"): 63, ("reference", "intact"): 63, ("t_graph", "reset"): 21}
    probed = [r for r in runs if r.probe_every]
    assert len(probed) == 21 and all(r.yaw_offset == 0.0 and r.controller == "t_graph" for r in probed)
    assert len({r.run_id for r in runs}) == len(runs)
    # 12 s at 50 Hz probed every 50 calls from call 0: 12 states per run -> 252 states, 1,512 calls
    assert len(probed) * len(range(0, 600, probed[0].probe_every)) == 252


def test_protocol_file_refuses_other_runs(cfg: StudyConfig, tmp_path: Path) -> None:
    runs = plan_runs(cfg)
    write_protocol(tmp_path, build_protocol(cfg, runs, "headless"))
    assert json.loads((tmp_path / "protocol.json").read_text())["checkpoints"]["t_graph"]["sha256"]
    with pytest.raises(ConfigError, match="other runs"):
        write_protocol(tmp_path, build_protocol(cfg, runs[:-1], "headless"))


@pytest.fixture(scope="module")
def small_study(cfg: StudyConfig, tmp_path_factory) -> tuple[Path, list]:
    out = tmp_path_factory.mktemp("study")
    runs = [r for r in plan_runs(cfg) if "flat-0.5-+0.00" in r.run_id]
    write_protocol(out, build_protocol(cfg, plan_runs(cfg), "headless"))
    run_headless(runs, out, cfg.controllers, 0.5, workers=0, progress=False)
    return out, runs


def test_every_run_has_a_row_and_a_complete_episode_file(small_study) -> None:
    out, runs = small_study
    rows = read_jsonl(out / "results.jsonl")
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in runs)
    for row in rows:
        assert set(ROW_FIELDS) <= set(row)
        ep = load_episode(out / "episodes" / f"{row['run_id']}.npz")
        assert len(ep["time"]) == row["steps"] + 1 and len(ep["targets"]) == row["steps"]
        assert set(ARRAY_FIELDS) <= set(ep)
        assert (row["controller"] == "t_graph") == (set(CORE_FIELDS) <= set(ep))


def test_probes_are_counterfactual_and_leave_the_rollout_unchanged(
    small_study, cfg: StudyConfig, tmp_path: Path
) -> None:
    out, runs = small_study
    probed = next(r for r in runs if r.probe_every)
    probes = [p for p in read_jsonl(out / "probes.jsonl") if p["run_id"] == probed.run_id]
    row = next(r for r in read_jsonl(out / "results.jsonl") if r["run_id"] == probed.run_id)
    assert [p["step"] for p in probes] == list(range(0, row["steps"], probed.probe_every))
    assert all(len(p["delta"]) == 6 and all(math.isfinite(d) for d in p["delta"]) for p in probes)
    assert probes[0]["delta"][probes[0]["kinds"].index("zero_motor_state")] == 0.0  # h = 0 at call 0 anyway
    from dataclasses import replace

    run_headless([replace(probed, probe_every=0)], tmp_path, cfg.controllers, 0.5, workers=0, progress=False)
    a = load_episode(out / "episodes" / f"{probed.run_id}.npz")
    b = load_episode(tmp_path / "episodes" / f"{probed.run_id}.npz")
    assert np.array_equal(a["q"], b["q"]) and np.array_equal(a["raw_action"], b["raw_action"])


def test_resume_skips_finished_runs(small_study, cfg: StudyConfig) -> None:
    out, runs = small_study
    before = (out / "results.jsonl").read_text()
    assert run_headless(runs, out, cfg.controllers, 0.5, workers=0, progress=False) == []
    assert (out / "results.jsonl").read_text() == before


def test_reset_run_differs_from_intact(small_study) -> None:
    out, _ = small_study
    rows = {r["run_id"]: r for r in read_jsonl(out / "results.jsonl")}
    intact = load_episode(out / "episodes" / "t_graph-intact-flat-0.5-+0.00.npz")
    reset = load_episode(out / "episodes" / "t_graph-reset-flat-0.5-+0.00.npz")
    n = min(len(intact["raw_action"]), len(reset["raw_action"]))
    assert np.array_equal(intact["raw_action"][0], reset["raw_action"][0])  # h = 0 at call 0 either way
    assert not np.array_equal(intact["raw_action"][:n], reset["raw_action"][:n])
    assert rows["t_graph-reset-flat-0.5-+0.00"]["intervention"] == "reset"


def test_cost_of_transport_is_work_over_weight_times_distance() -> None:
    force = np.full((50, 29), 2.0)
    qd = np.full((51, 29), 0.5)
    cot = cost_of_transport(force, qd, 1.0, mass=10.0, policy_hz=50.0)
    assert cot == pytest.approx(50 * 29 * 1.0 / 50.0 / (10.0 * 9.81 * 1.0))
    assert cost_of_transport(force, qd, -0.1, 10.0, 50.0) is None


def test_action_smoothness_and_yaw_drift() -> None:
    assert action_smoothness(np.ones((10, 29))) == 0.0
    q = np.zeros((3, 29))
    q[1] = 0.1
    assert action_smoothness(q) > 0
    a, b = 3.1, -3.1  # crossing +-pi: drift is small
    quat = np.array([[math.cos(a / 2), 0, 0, math.sin(a / 2)], [math.cos(b / 2), 0, 0, math.sin(b / 2)]])
    assert yaw_drift(quat) == pytest.approx(2 * math.pi - 6.2)


def test_rows_split_their_time(small_study) -> None:
    out, _ = small_study
    for row in read_jsonl(out / "results.jsonl"):
        assert 0 < row["policy_s"] < row["wall_s"]
        assert (row["probe_s"] > 0) == (row["probes"] > 0)


def test_a_redone_runs_partial_probe_lines_are_dropped(tmp_path: Path) -> None:
    from fly_g1_study.records import append_jsonl, drop_partial_probes

    lines = [
        {"run_id": rid, "step": s, "kinds": ["k"], "delta": [0.1]} for rid in ("a", "b") for s in (0, 50)
    ]
    for line in lines:
        append_jsonl(tmp_path / "probes.jsonl", line)
    drop_partial_probes(tmp_path, {"b", "c"})
    assert read_jsonl(tmp_path / "probes.jsonl") == lines[:2]
    drop_partial_probes(tmp_path / "none", {"a"})  # no probe file: nothing to do


def test_probe_blocks_of_the_ros_back_end_probe_the_headless_calls() -> None:
    from fly_g1_study.ros_client import probe_blocks

    blocks = probe_blocks(50, 600)
    assert [t for t, _ in blocks] == list(range(0, 600, 50)) and sum(n for _, n in blocks) == 600
    assert probe_blocks(50, 120) == [(0, 50), (50, 50), (100, 20)]
    with pytest.raises(ValueError):
        probe_blocks(0, 600)


def test_compare_two_study_directories_rows_probes_and_timing() -> None:
    from fly_g1_study.compare import compare_probes, compare_rows, successes, timing

    row = {
        "run_id": "a",
        "controller": "t_graph",
        "intervention": "intact",
        "success": True,
        "terminated": False,
        "termination_type": "",
        "steps": 600,
        "forward_displacement": 3.0,
        "lateral_displacement": 0.1,
        "velocity_rmse": 0.2,
        "cost_of_transport": 1.0,
        "action_smoothness": 0.01,
        "yaw_drift": None,
        "wall_s": 6.0,
        "probes": 12,
    }
    other = {**row, "run_id": "b", "controller": "reference", "success": False, "attempts": 2}
    t = timing([row, other])
    assert (t["runs"], t["calls"], t["sim_s"], t["run_wall_s"], t["run_rtf"]) == (2, 1200, 24.0, 12.0, 2.0)
    assert (t["probes"], t["retried"]) == (24, 1)
    assert successes([row, other]) == {"t_graph/intact": (1, 1), "reference/intact": (0, 1)}
    c = compare_rows([row, other], [row, {**other, "steps": 599, "velocity_rmse": 0.2 + 1e-6}])
    assert (c["matched"], c["exact_differ"], c["close_differ"]) == (2, ["b"], ["b"])
    p = {"run_id": "a", "step": 0, "kinds": ["x", "y"], "delta": [0.5, 0.25]}
    q = compare_probes([p, {**p, "step": 50}], [{**p, "delta": [0.5, 0.25 + 1e-7]}])
    assert (q["identical"], q["only_a"], q["kinds_differ"]) == (0, [("a", 50)], [])
    assert q["max_abs_delta_diff"] == pytest.approx(1e-7)


ONE_CONDITION = "flat-0.5-+0.00"  # t_graph intact (probed), reference, t_graph reset


def _cut_last_line_in_half(path: Path) -> bytes:
    """Cut ``path``'s last line in half (what a crash mid-write leaves); returns the fragment."""
    data = path.read_bytes()
    start = data.rstrip(b"\n").rfind(b"\n") + 1
    fragment = data[start : start + (len(data) - start) // 2]
    path.write_bytes(data[:start] + fragment)
    return fragment


def test_a_torn_last_row_is_set_aside_and_its_run_redone(
    small_study, cfg: StudyConfig, tmp_path: Path
) -> None:
    import shutil

    from fly_g1_study.analysis import load
    from fly_g1_study.digest import WALL_KEYS

    src, runs = small_study
    out = tmp_path / "study"
    shutil.copytree(src, out)
    before = {r["run_id"]: r for r in read_jsonl(out / "results.jsonl")}
    torn_id = read_jsonl(out / "results.jsonl")[-1]["run_id"]
    fragment = _cut_last_line_in_half(out / "results.jsonl")
    redone = run_headless(runs, out, cfg.controllers, 0.5, workers=0, progress=False)
    assert [r["run_id"] for r in redone] == [torn_id]
    assert (out / "results.jsonl.torn").read_bytes() == fragment + b"\n"  # the fragment is kept aside
    rows = read_jsonl(out / "results.jsonl")
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in runs)  # each exactly once
    again = {r["run_id"]: r for r in rows}
    clean = lambda r: {k: v for k, v in r.items() if k not in WALL_KEYS}  # noqa: E731
    assert clean(again[torn_id]) == clean(before[torn_id])  # the redone run's row, as before
    key = lambda p: json.dumps(p, sort_keys=True)  # noqa: E731
    assert sorted(map(key, read_jsonl(out / "probes.jsonl"))) == sorted(
        map(key, read_jsonl(src / "probes.jsonl"))
    )
    assert run_headless(runs, out, cfg.controllers, 0.5, workers=0, progress=False) == []
    assert len(load([out]).rows) == len(runs)


def test_a_bad_middle_row_stops_the_resume_naming_it_and_changes_nothing(
    small_study, cfg: StudyConfig, tmp_path: Path
) -> None:
    import shutil

    from fly_g1_study.analysis import AnalysisError, load
    from fly_g1_study.records import RecordError

    src, runs = small_study
    out = tmp_path / "study"
    shutil.copytree(src, out)
    lines = (out / "results.jsonl").read_bytes().splitlines(keepends=True)
    lines[1] = lines[1][: len(lines[1]) // 2] + b"\n"
    (out / "results.jsonl").write_bytes(b"".join(lines))
    before = {f.name: f.read_bytes() for f in out.iterdir() if f.is_file()}
    with pytest.raises(RecordError, match=r"results.jsonl: line 2 is not JSON"):
        run_headless(runs, out, cfg.controllers, 0.5, workers=0, progress=False)
    with pytest.raises(AnalysisError, match="line 2 is not JSON"):
        load([out])
    assert {f.name: f.read_bytes() for f in out.iterdir() if f.is_file()} == before


def test_a_study_that_failed_to_start_leaves_no_protocol_blocking_the_rerun(tmp_path: Path) -> None:
    from fly_g1_study.cli import main

    broken = tmp_path / "truncated.onnx"
    broken.write_bytes(Path(INIT).read_bytes()[:100_000])
    out = tmp_path / "study"
    argv = ["--out", str(out), "--only", f"t_graph-intact-{ONE_CONDITION}", "--workers", "0", "--no-progress"]
    with pytest.raises(ConfigError, match=r"truncated\.onnx"):
        main([*argv, "--checkpoint", str(broken)])
    assert not (out / "protocol.json").exists()
    assert main([*argv, "--checkpoint", INIT]) == 0
    assert [r["run_id"] for r in read_jsonl(out / "results.jsonl")] == [f"t_graph-intact-{ONE_CONDITION}"]


def test_a_study_that_fails_before_any_row_removes_its_new_protocol(tmp_path: Path, monkeypatch) -> None:
    from fly_g1_study import cli

    def fail(*args, **kwargs) -> None:
        raise RuntimeError("the back end failed before its first run")

    monkeypatch.setattr(cli, "_run_backend", fail)
    out = tmp_path / "study"
    argv = ["--out", str(out), "--only", f"t_graph-intact-{ONE_CONDITION}", "--checkpoint", INIT]
    with pytest.raises(RuntimeError, match="before its first run"):
        cli.main(argv)
    assert not (out / "protocol.json").exists()
