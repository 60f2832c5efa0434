"""fly_g1_sim.publisher_watch without DDS: when a node warns about other publishers of its output."""

from __future__ import annotations

from fly_g1_sim.publisher_watch import PublisherWatch


def test_alone_nothing_is_said() -> None:
    watch = PublisherWatch("/fly_g1/joint_targets", "/policy_node")
    assert watch.update(["/policy_node"]) is None and watch.update([]) is None


def test_a_second_node_of_the_same_name_is_reported_once() -> None:
    watch = PublisherWatch("/fly_g1/joint_targets", "/policy_node")
    text = watch.update(["/policy_node", "/policy_node"])
    assert (
        text is not None
        and "1 other publisher(s) of /fly_g1/joint_targets" in text
        and "/policy_node" in text
    )
    assert watch.update(["/policy_node", "/policy_node"]) is None


def test_a_change_of_the_others_is_reported_and_their_end_too() -> None:
    watch = PublisherWatch("/joint_states", "/sim_node")
    watch.update(["/sim_node", "/other"])
    assert "2 other publisher(s)" in watch.update(["/sim_node", "/other", "/third"])
    assert watch.update(["/sim_node"]) == "/joint_states: no other publisher any more"
