"""A bag cut in half and a bag with a live intervention: `ros2 bag reindex` takes what `ros2 bag info`
names, the analysis reads the episode up to where the bag ends and marks it incomplete, and an
intervention recorded on /fly_g1/events classifies the run (synthetic bags, no DDS)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from fly_g1_sim.bag.episode_events import (
    INTERVENTION_END,
    INTERVENTION_START,
    InterventionPeriod,
    intervention_label,
    intervention_periods,
)
from test_support.episode_bag import truncate_half, write_episode_bag
from test_support.rosenv import require_ros

STEPS = 60


def run(*cmd: str) -> subprocess.CompletedProcess:
    """``python -m cmd...`` in this environment (fly_g1_sim.cli.ros2 = ros2, fly_g1_study.main = fly-g1)."""
    return subprocess.run([sys.executable, "-m", *cmd], capture_output=True, text=True, timeout=300)


@pytest.fixture
def half(tmp_path: Path) -> Path:
    """A bag directory whose MCAP file is cut at half its size (metadata.yaml as the recorder left it)."""
    require_ros()
    mcap = write_episode_bag(tmp_path / "ep", STEPS)
    truncate_half(mcap)
    return mcap


def held_states(mcap: Path) -> int:
    from fly_g1_sim.bag.reader import scan_file

    return scan_file(mcap).counts["/joint_states"]


def test_info_of_a_cut_file_names_it_and_reindex_of_that_file_finishes_its_bag(half: Path) -> None:
    info = run("fly_g1_sim.cli.ros2", "bag", "info", str(half))
    assert info.returncode == 0 and f"run 'ros2 bag reindex {half}'" in info.stderr, info.stderr
    res = run("fly_g1_sim.cli.ros2", "bag", "reindex", str(half))
    assert res.returncode == 0, res.stderr
    assert f"a storage file of bag directory '{half.parent}': reindexed that directory" in res.stdout
    after = run("fly_g1_sim.cli.ros2", "bag", "info", str(half.parent))
    assert "Finished:          yes" in after.stdout and after.stderr == "", after.stderr


def test_reindex_of_a_lone_cut_file_finishes_it_in_place_and_keeps_its_custom_data(half: Path) -> None:
    from fly_g1_sim.bag.reader import open_bag, scan_file

    lone = half.parent.parent / "lone" / "half.mcap"
    lone.parent.mkdir()
    shutil.copy(half, lone)
    res = run("fly_g1_sim.cli.ros2", "bag", "reindex", str(lone))
    assert res.returncode == 0, res.stderr
    assert "single-file bag" in res.stdout and "reindexed in place" in res.stdout, res.stdout
    assert scan_file(lone).complete and (lone.parent / "half.mcap.unfinished").is_file()
    assert not (lone.parent / "metadata.yaml").exists()
    assert open_bag(lone).custom_data == {"controller": "t_graph"}


@pytest.mark.parametrize("how", ["cut", "cut_then_reindexed", "lone_file"])
def test_a_cut_bag_is_analysed_up_to_where_it_ends_and_marked_incomplete(half: Path, how: str) -> None:
    from fly_g1_sim.bag.recover import reindex
    from fly_g1_study.bag_episode import read_bag_episode

    states = held_states(half)
    target: Path = half.parent
    if how == "cut_then_reindexed":
        reindex(half)
    elif how == "lone_file":
        target = half.parent.parent / "half.mcap"
        shutil.copy(half, target)
    row, arrays = read_bag_episode(target)
    assert 1 <= row["steps"] == states - 1 < STEPS
    assert arrays["q"].shape[0] == row["steps"] + 1 and row["controller"] == "t_graph"
    assert row["complete"] is False and row["success"] is False
    assert f"the bag ends at step {row['steps']}" in row["incomplete"]


def test_the_reason_of_a_cut_file_names_the_truncation(half: Path) -> None:
    from fly_g1_study.bag_episode import read_bag_episode

    row, _ = read_bag_episode(half.parent)
    assert "truncated after byte" in row["incomplete"], row["incomplete"]


def test_a_whole_bag_is_complete(tmp_path: Path) -> None:
    require_ros()
    from fly_g1_study.bag_episode import read_bag_episode

    write_episode_bag(tmp_path / "ep", STEPS)
    row, _ = read_bag_episode(tmp_path / "ep")
    assert (row["complete"], row["incomplete"], row["steps"]) == (True, "", STEPS)


def test_an_incomplete_episode_is_in_no_success_denominator(tmp_path: Path, half: Path) -> None:
    from fly_g1_study.analysis import load
    from fly_g1_study.summary import run_counts

    write_episode_bag(tmp_path / "whole", STEPS)
    data = load([tmp_path / "whole", half.parent])
    assert len(data.rows) == 2 and run_counts(data)["GraphSuccess"] == 1


@pytest.mark.parametrize(
    ("marks", "label"),
    [
        ((), "intact"),
        (((INTERVENTION_START, "motor_state_reset", 20),), "live_reset"),
        (((INTERVENTION_START, "motor_state_reset", 0),), "reset"),
        (((INTERVENTION_START, "zero_input", 5), (INTERVENTION_END, "zero_input", 15)), "substitution"),
    ],
    ids=["none", "live_reset", "reset_from_0", "substitution"],
)
def test_a_bag_is_classified_by_its_recorded_intervention(tmp_path: Path, marks, label: str) -> None:
    require_ros()
    from fly_g1_study.bag_episode import read_bag_episode

    write_episode_bag(tmp_path / "ep", STEPS, interventions=marks)
    row, _ = read_bag_episode(tmp_path / "ep")
    assert row["intervention"] == label and row["run_id"].startswith(f"t_graph-{label}-")


def test_a_live_reset_bag_is_not_among_the_intact_runs(tmp_path: Path) -> None:
    require_ros()
    from fly_g1_study.analysis import load
    from fly_g1_study.summary import run_counts

    write_episode_bag(tmp_path / "intact", STEPS)
    write_episode_bag(
        tmp_path / "live", STEPS, interventions=((INTERVENTION_START, "motor_state_reset", 20),)
    )
    data = load([tmp_path / "intact", tmp_path / "live"])
    assert run_counts(data)["GraphSuccess"] == 1
    assert data.find(intervention="live_reset")["interventions"] == ["motor_state_reset@20-"]


def test_analyze_prints_the_incomplete_episode_and_the_intervention(tmp_path: Path, half: Path) -> None:
    write_episode_bag(
        tmp_path / "live", STEPS, interventions=((INTERVENTION_START, "motor_state_reset", 20),)
    )
    out = tmp_path / "an"
    bags = [str(half.parent), str(tmp_path / "live")]
    res = run("fly_g1_study.main", "analyze", *bags, "--out", str(out), "--no-images")
    assert res.returncode == 0, res.stderr
    assert f"INCOMPLETE episode t_graph-intact-flat-0.5-+0.00 ({half.parent})" in res.stdout, res.stdout
    assert "intervention live_reset in" in res.stdout and "motor_state_reset@20-" in res.stdout
    assert "GraphSuccess                       0/0" in res.stdout


def _ev(kind: int, name: str, step: int) -> SimpleNamespace:
    return SimpleNamespace(kind=kind, reason=name, step=step)


def test_intervention_periods_pair_starts_with_ends_and_drop_starts_after_the_end() -> None:
    events = [
        _ev(INTERVENTION_START, "motor_state_reset", 30),
        _ev(INTERVENTION_END, "zero_input", 12),
        _ev(INTERVENTION_START, "zero_input", 2),
        _ev(INTERVENTION_START, "late", 99),
        _ev(0, "", 0),
    ]
    assert intervention_periods(events, last_step=60) == [
        InterventionPeriod("zero_input", 2, 12),
        InterventionPeriod("motor_state_reset", 30, None),
    ]


def test_a_reset_switched_off_before_the_end_is_a_live_reset() -> None:
    assert intervention_label([InterventionPeriod("motor_state_reset", 0, 40)], False) == "live_reset"
    assert intervention_label([], True) == "reset"
    assert intervention_label([], False, "live_motor_state_reset") == "live_motor_state_reset"
    assert intervention_label([], False, "none") == "intact"


class _FullDisk:
    """A file whose every write fails as on a full disk (ENOSPC); the rest goes to the real file."""

    def __init__(self, real) -> None:
        self._real = real

    def write(self, data) -> int:
        import errno
        import os

        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def __getattr__(self, name: str):
        return getattr(self._real, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self._real.close()


def test_reindex_on_a_full_disk_is_one_clear_error_and_leaves_no_temp_file(half: Path, monkeypatch, capsys):
    import builtins

    from fly_g1_sim.bag import recover
    from fly_g1_sim.cli.verbs.bag_commands import main

    real_open = builtins.open

    def full_open(path, mode="r", *args, **kwargs):
        f = real_open(path, mode, *args, **kwargs)
        return _FullDisk(f) if str(path).endswith(".reindex.tmp") else f

    before = {p.name: p.read_bytes() for p in half.parent.iterdir()}
    monkeypatch.setattr(recover, "open", full_open, raising=False)
    assert main(["reindex", str(half.parent)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "ros2 bag reindex: error:" in err and "No space left on device" in err and half.name in err
    assert {p.name: p.read_bytes() for p in half.parent.iterdir()} == before  # no temp file, nothing changed
    monkeypatch.undo()
    assert main(["reindex", str(half.parent)]) == 0  # space again: the same command finishes the bag
    assert (half.parent / f"{half.name}.unfinished").is_file()


def test_analyze_warns_of_an_unknown_controller_and_counts_it_under_its_name(tmp_path: Path) -> None:
    import json

    require_ros()
    write_episode_bag(tmp_path / "graph", STEPS)
    write_episode_bag(tmp_path / "odd", STEPS, controller="banana")
    out = tmp_path / "an"
    bags = [str(tmp_path / "graph"), str(tmp_path / "odd")]
    res = run("fly_g1_study.main", "analyze", *bags, "--out", str(out), "--no-images")
    assert res.returncode == 0, res.stderr
    assert (
        "warning: controller 'banana' of banana-intact-flat-0.5-+0.00 is an unknown controller" in res.stderr
    )
    assert "banana/intact 0/1 (not in the macros)" in res.stdout and "t_graph/intact 0/1" in res.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert {"controller": "banana", "intervention": "intact", "successes": 0, "runs": 1} in summary[
        "controllers"
    ]
    assert summary["uncounted"] == {"banana": ["banana-intact-flat-0.5-+0.00"]}
    assert summary["denominators"]["GraphSuccess"] == 1  # the t_graph bag only
