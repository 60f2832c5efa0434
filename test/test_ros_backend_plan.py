"""The ROS back end's plan and records without DDS: a graph per group, bag names, what a graph that fails
or is interrupted still writes, and that a resumed study reruns only the runs without a row."""

from __future__ import annotations

from pathlib import Path

import pytest

from fly_g1_sim.typed_config import load
from fly_g1_study import ros_backend
from fly_g1_study.protocol import plan_runs
from fly_g1_study.records import RecordError, append_jsonl, read_jsonl


@pytest.fixture(scope="module")
def runs():
    return plan_runs(load("study"))


def test_a_graph_per_controller_and_intervention_in_plan_order(runs) -> None:
    groups = ros_backend.plan_graphs(runs)
    assert [(g[0].controller, g[0].intervention, len(g)) for g in groups] == [
        ("t_graph", "intact", 63),
        ("reference", "intact", 63),
        ("t_graph", "reset", 21),
    ]
    assert sorted(r.run_id for g in groups for r in g) == sorted(r.run_id for r in runs)
    for g in groups:
        assert [r.run_id for r in g] == [r.run_id for r in runs if r in g]
    assert {r.probe_every > 0 for r in groups[0]} == {True, False}  # probed and unprobed runs share a graph


def test_bags_are_numbered_per_group_and_unreferenced_ones_removed(tmp_path: Path) -> None:
    bags = tmp_path / "bags"
    assert ros_backend.next_bag(bags, "reference-intact") == bags / "reference-intact-01"
    for name in ("reference-intact-01", "reference-intact-03", "t_graph-intact-01"):
        (bags / name).mkdir(parents=True)
    assert ros_backend.next_bag(bags, "reference-intact") == bags / "reference-intact-04"
    assert ros_backend.next_bag(bags, "t_graph-reset") == bags / "t_graph-reset-01"
    ros_backend.remove_unreferenced_bags(tmp_path, [{"bag": "bags/reference-intact-03"}])
    assert sorted(p.name for p in bags.iterdir()) == ["reference-intact-03"]


def _fake_episode(run) -> tuple[dict, dict]:
    row = {"run_id": run.run_id, "forward_displacement": 1.0, "terrain_seed": 0, "steps": 600}
    return row, {}


@pytest.fixture
def no_measures(monkeypatch, tmp_path: Path):
    """No measures from fake arrays, and the graphs' log folders under ``tmp_path``."""
    import tempfile

    monkeypatch.setattr(ros_backend, "extra_measures", lambda *a: {})
    monkeypatch.setattr(ros_backend, "robot_mass", lambda: 35.0)
    mkdtemp = tempfile.mkdtemp
    monkeypatch.setattr(tempfile, "mkdtemp", lambda **kw: mkdtemp(dir=tmp_path))


@pytest.mark.parametrize("stop", [KeyboardInterrupt, RuntimeError], ids=["interrupt", "failure"])
def test_a_stopped_graph_still_writes_its_finished_episodes(
    tmp_path: Path, monkeypatch, runs, no_measures, stop: type[BaseException]
) -> None:
    group = ros_backend.plan_graphs(runs)[1][:3]

    def drive(todo, bag, cfg, logs, finished) -> None:
        bag.mkdir(parents=True)
        finished.append(ros_backend.Finished(todo[0], [], 0.0, 2.5))
        raise stop("graph stopped during the second episode")

    monkeypatch.setattr(ros_backend, "_drive", drive)
    monkeypatch.setattr(
        "fly_g1_study.bag_episode.read_bag_episodes", lambda bag: [_fake_episode(r) for r in group[:2]]
    )
    written = []
    with pytest.raises(stop):
        ros_backend.run_graph(group, tmp_path, load("study"), lambda run, row, *_: written.append(row))
    assert [(r["run_id"], r["bag"], r["bag_episode"], r["wall_s"]) for r in written] == [
        (group[0].run_id, "bags/reference-intact-01", 0, 2.5)
    ]


def test_an_episode_of_another_condition_is_redone_not_recorded(
    tmp_path: Path, monkeypatch, runs, no_measures
) -> None:
    group = ros_backend.plan_graphs(runs)[1][:2]

    def drive(todo, bag, cfg, logs, finished) -> None:
        bag.mkdir(parents=True)
        finished.extend(ros_backend.Finished(r, [], 0.0, 1.0) for r in todo)

    monkeypatch.setattr(ros_backend, "_drive", drive)
    bad = RecordError("bag x: /fly_g1/joint_targets lacks steps [7]")
    monkeypatch.setattr(
        "fly_g1_study.bag_episode.read_bag_episodes", lambda bag: [_fake_episode(group[1]), bad]
    )
    written = []
    redo = ros_backend.run_graph(group, tmp_path, load("study"), lambda run, row, *_: written.append(row))
    assert written == [] and redo == group


def test_a_resumed_study_reruns_only_the_runs_without_a_row(
    tmp_path: Path, monkeypatch, runs, no_measures
) -> None:
    cfg = load("study")
    picked = [ros_backend.plan_graphs(runs)[i][0] for i in range(3)]
    append_jsonl(tmp_path / "results.jsonl", {"run_id": picked[1].run_id, "bag": "bags/reference-intact-01"})
    (tmp_path / "bags" / "reference-intact-01").mkdir(parents=True)
    (tmp_path / "bags" / "t_graph-intact-01").mkdir(parents=True)  # a graph that did not finish
    append_jsonl(tmp_path / "probes.jsonl", {"run_id": picked[0].run_id, "step": 0})  # ... nor its run
    graphs = []

    def run_graph(todo, out, cfg, write) -> list:
        graphs.append([r.run_id for r in todo])
        for r in todo:
            write(r, {"run_id": r.run_id}, {}, [])
        return []

    monkeypatch.setattr(ros_backend, "run_graph", run_graph)
    monkeypatch.setattr(ros_backend, "save_episode", lambda path, arrays: None)
    ros_backend.run_ros(picked, tmp_path, cfg, progress=False)
    assert graphs == [[picked[0].run_id], [picked[2].run_id]]
    order = [picked[1].run_id, picked[0].run_id, picked[2].run_id]  # the old row first
    assert [r["run_id"] for r in read_jsonl(tmp_path / "results.jsonl")] == order
    assert read_jsonl(tmp_path / "probes.jsonl") == []
    assert sorted(p.name for p in (tmp_path / "bags").iterdir()) == ["reference-intact-01"]


def test_a_graph_process_stops_on_sigint_not_by_kill(tmp_path: Path) -> None:
    """start_process holds SIGINT/SIGTERM back in the study process only: the child must still take the
    SIGINT of stop() (an inherited mask would leave every stop to the SIGKILL after the grace)."""
    import signal
    import sys
    import time

    started: list[ros_backend.GraphProcess] = []
    code = "import time; print('up', flush=True); time.sleep(60)"
    try:
        proc = ros_backend.start_process(started, [sys.executable, "-c", code], {}, tmp_path, "sleeper")
        assert proc.wait_text(("up",), 30), proc.text()
        t0 = time.monotonic()
        rc = proc.stop(grace=20.0)
        assert rc != -signal.SIGKILL and time.monotonic() - t0 < 10.0, (rc, proc.text())
        assert "KeyboardInterrupt" in proc.text()
    finally:
        for p in started:
            p.stop(grace=1.0)
