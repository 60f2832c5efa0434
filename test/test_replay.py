"""Exact replay: a lockstep episode recorded by recorder_node re-simulates bit-identically from its bag."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STEPS = 100


def record_lockstep_episode(procs, env, bag, controller: str, steps: int) -> None:
    """Record sim_node + policy_node running one lockstep episode of ``steps`` calls into ``bag``."""
    rec = procs.start(
        ["ros2", "bag", "record", "-a", "-o", str(bag), "--custom-data", f"controller={controller}"], env
    )
    sim_args = ["mode:=lockstep", f"max_steps:={steps}", "lockstep_timeout:=5.0", "wait_for_policy:=60.0"]
    sim = procs.start(
        ["ros2", "run", "fly_g1_sim", "sim_node", "--ros-args", *[x for a in sim_args for x in ("-p", a)]],
        env,
    )
    assert rec.wait_for_output("subscribed to /joint_states", 60), rec.output() + sim.output()
    assert rec.wait_for_output("subscribed to /fly_g1/odom", 10), rec.output()
    policy = procs.start(
        ["ros2", "run", "fly_g1_sim", "policy_node", "--ros-args", "-p", f"controller:={controller}"], env
    )
    assert sim.wait_for_output("episode over", 120), sim.output() + policy.output()
    import time

    time.sleep(1.5)  # the recorder receives the final messages
    procs.stop(rec)
    assert "closed" in rec.output(), rec.output()


def test_recorded_lockstep_episode_replays_exactly(ros_env, procs, tmp_path):
    from fly_g1_sim.bag.exact import check_replay

    bag = tmp_path / "episode"
    record_lockstep_episode(procs, ros_env, bag, "reference", STEPS)
    result = check_replay(bag)
    assert result.ok, result.mismatches
    assert result.episode.steps == STEPS and result.compared_states == STEPS + 1


def test_replay_check_detects_a_wrong_controller(ros_env, procs, tmp_path):
    """The same bag claimed to come from another controller must not pass (the check can fail)."""
    import yaml

    from fly_g1_sim.bag.exact import check_replay

    bag = tmp_path / "episode"
    record_lockstep_episode(procs, ros_env, bag, "reference", 30)
    meta = bag / "metadata.yaml"
    data = yaml.safe_load(meta.read_text())
    data["rosbag2_bagfile_information"]["custom_data"]["controller"] = "hold"
    meta.write_text(yaml.safe_dump(data))
    result = check_replay(bag)
    assert not result.ok
    assert any("joint positions differ" in m for m in result.mismatches), result.mismatches
