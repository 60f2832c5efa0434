"""Duplicate nodes on one domain: a second policy's targets are rejected by a lockstep sim_node, and
nodes warn about other publishers of their output topic."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = pytest.mark.ros

PERIOD = 0.02


def tagged_responder(ros, tag: str, targets: np.ndarray):
    """A lockstep policy answering every observation with ``targets``, its messages tagged ``tag``
    (header.frame_id, as policy_node tags its own)."""
    from test_support.rosclient import Responder, joint_targets

    def answer(step, obs):
        msg = joint_targets(step, obs.header.stamp, targets)
        msg.header.frame_id = tag
        return [msg]

    return Responder(ros, answer)


def test_lockstep_sim_keeps_to_one_policy_and_counts_the_second(ros_env, procs, ros):
    from std_srvs.srv import Trigger
    from test_sim_node import _reference_positions

    from fly_g1_sim.joints import SDK_JOINT_NAMES
    from test_support.rosclient import RosClient, hold_targets, stamp_sec

    good = hold_targets()
    other = good.copy()
    other[SDK_JOINT_NAMES.index("left_knee_joint")] += 0.5
    sim = procs.start_node(
        "sim_node", ros_env, "sim_node ready", mode="lockstep", lockstep_timeout=2.0, error_throttle=0.0,
        end_on_termination=False,
    )  # fmt: skip
    first = tagged_responder(ros, "/policy_node pid 1", good)
    obs = first.observations
    assert sim.wait_for_output("the episode starts (lockstep)", timeout=30), sim.output()
    with RosClient(ros_env) as second_client:
        tagged_responder(second_client, "/policy_node pid 2", other)
        assert sim.wait_for_output("rejected joint targets from a second source '/policy_node pid 2'", 30), (
            sim.output()
        )
        n = len(obs)
        assert ros.wait_until(lambda: len(obs) >= n + 20, timeout=30), sim.output()
    stats = json.loads(ros.call(Trigger, "/sim_node/input_stats", Trigger.Request(), 20).message)
    assert stats["/fly_g1/joint_targets"]["rejected"] > 0, stats
    last = obs.last()
    step = round(stamp_sec(last.header.stamp) / PERIOD)
    np.testing.assert_array_equal(np.asarray(last.position), _reference_positions(good, step))


def test_a_second_policy_node_is_warned_about(ros_env, procs):
    first = procs.start_node("policy_node", ros_env, "policy_node ready", controller="hold")
    procs.start_node("policy_node", ros_env, "policy_node ready", controller="hold")
    needle = "1 other publisher(s) of /fly_g1/joint_targets besides this node: /policy_node"
    assert first.wait_for_output(needle, timeout=30), first.output()
