"""Exact replay: a lockstep episode recorded by recorder_node re-simulates bit-identically from its bag."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from fly_g1_sim.bridge import TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_TARGETS
from test_support.bagwait import wait_for_bag
from test_support.episode_bag import truncate_half

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STEPS = 100


def record_lockstep_episode(
    procs, env, bag, controller: str, steps: int, recorder_params: tuple[str, ...] = ()
) -> None:
    """Record sim_node + policy_node running one lockstep episode of ``steps`` calls into ``bag``
    (``recorder_params``: ``name:=value`` parameters of the recorder)."""
    extra = ["--ros-args", *[x for p in recorder_params for x in ("-p", p)]] if recorder_params else []
    rec = procs.start(
        ["ros2", "bag", "record", "-a", "-o", str(bag), "--custom-data", f"controller={controller}", *extra],
        env,
    )
    sim_args = [
        "mode:=lockstep", f"max_steps:={steps}", "lockstep_timeout:=5.0", "wait_for_policy:=60.0",
        "start_paused:=true",
    ]  # fmt: skip
    sim = procs.start(
        ["ros2", "run", "fly_g1_sim", "sim_node", "--ros-args", *[x for a in sim_args for x in ("-p", a)]],
        env,
    )
    assert rec.wait_for_output("subscribed to /joint_states", 60), rec.output() + sim.output()
    assert rec.wait_for_output("subscribed to /fly_g1/odom", 10), rec.output()
    policy = procs.start(
        ["ros2", "run", "fly_g1_sim", "policy_node", "--ros-args", "-p", f"controller:={controller}"], env
    )
    # the sim steps only once the recorder takes the policy's targets too, so call 0's are in the bag
    assert rec.wait_for_output(f"subscribed to {TOPIC_TARGETS} ", 60), rec.output() + policy.output()
    unpause = subprocess.run(
        [sys.executable, "-m", "fly_g1_sim.cli.ros2", "service", "call", "/sim_node/set_pause",
         "std_srvs/srv/SetBool", "{data: false}"],
        env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert unpause.returncode == 0, unpause.stdout + unpause.stderr
    assert sim.wait_for_output("episode over", 120), sim.output() + policy.output()
    counts = wait_for_bag(
        bag, lambda c: c.get(TOPIC_EVENTS, 0) >= 2 and c.get(TOPIC_JOINT_STATES, 0) > steps, 60
    )
    assert counts.get(TOPIC_EVENTS, 0) >= 2, counts  # the RESET and the final event are on disk
    procs.stop(rec)
    assert "closed" in rec.output(), rec.output()


def test_recorded_lockstep_episode_replays_exactly(ros_env, procs, tmp_path):
    from fly_g1_study.exact import check_replay

    bag = tmp_path / "episode"
    record_lockstep_episode(procs, ros_env, bag, "reference", STEPS)
    result = check_replay(bag)
    assert result.ok, result.mismatches
    assert result.episode.steps == STEPS and result.compared_states == STEPS + 1


def test_replay_check_detects_a_wrong_controller(ros_env, procs, tmp_path):
    """The same bag claimed to come from another controller must not pass (the check can fail)."""
    import yaml

    from fly_g1_study.exact import check_replay

    bag = tmp_path / "episode"
    record_lockstep_episode(procs, ros_env, bag, "reference", 30)
    meta = bag / "metadata.yaml"
    data = yaml.safe_load(meta.read_text())
    data["rosbag2_bagfile_information"]["custom_data"]["controller"] = "hold"
    meta.write_text(yaml.safe_dump(data))
    result = check_replay(bag)
    assert not result.ok
    assert any("joint positions differ" in m for m in result.mismatches), result.mismatches


def fly_g1(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "fly_g1_study.main", *args], capture_output=True, text=True, timeout=300
    )


def ros2(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "fly_g1_sim.cli.ros2", *args], capture_output=True, text=True, timeout=120
    )


def test_a_recorded_episode_cut_in_half_is_checked_and_analysed_up_to_where_it_ends(ros_env, procs, tmp_path):
    """`ros2 bag info` of the cut file names the reindex to run; that reindex works; replay-check and
    analyze, on the cut bag and on the reindexed one, take the steps it holds and say it is incomplete."""
    bag = tmp_path / "episode"
    # chunks of 64 KiB: the first half of the file holds complete chunks of the episode on any machine
    record_lockstep_episode(procs, ros_env, bag, "reference", STEPS, ("chunk_size:=65536",))
    mcap = bag / "episode_0.mcap"
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    truncate_half(cut / mcap.name)
    reindexed = tmp_path / "reindexed"
    shutil.copytree(cut, reindexed)
    info = ros2("bag", "info", str(reindexed / mcap.name))
    assert f"run 'ros2 bag reindex {reindexed / mcap.name}'" in info.stderr, info.stderr
    res = ros2("bag", "reindex", str(reindexed / mcap.name))
    assert res.returncode == 0 and "reindexed that directory" in res.stdout, res.stdout + res.stderr
    for target in (cut, reindexed):
        check = fly_g1("replay-check", str(target))
        assert check.returncode == 0, check.stdout + check.stderr
        assert "INCOMPLETE at step" in check.stdout and "EXACT" in check.stdout, check.stdout
        assert "incomplete episode: no final event" in check.stdout, check.stdout
        out = tmp_path / f"analysis_{target.name}"
        an = fly_g1("analyze", str(target), "--out", str(out), "--no-images")
        assert an.returncode == 0, an.stdout + an.stderr
        assert "INCOMPLETE episode reference-intact-" in an.stdout, an.stdout
        assert f"({target}): analysed " in an.stdout, an.stdout
