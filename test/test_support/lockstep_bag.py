"""A recorded lockstep episode answered by the in-test Responder: the bag both visualisation tests read."""

from __future__ import annotations

from pathlib import Path

SCENE_TOPICS = ("/tf ", "/tf_static", "/robot_description", "/fly_g1/terrain")
"""What the recorder must have subscribed to before the episode starts (the trailing space tells /tf from
/tf_static in its log)."""


def record_lockstep_episode(
    out: Path, terrain: str, steps: int, record_args: list[str], wait_topics: tuple[str, ...] = SCENE_TOPICS
) -> Path:
    """Record ``steps`` lockstep calls of sim_node on ``terrain`` into the bag directory ``out`` with
    ``ros2 bag record <record_args>``; every process is stopped, also on failure. Returns ``out``."""
    from test_support.processes import ProcessGroup
    from test_support.rosclient import Responder, RosClient
    from test_support.rosenv import make_ros_env

    env = make_ros_env()
    procs = ProcessGroup()
    try:
        rec = procs.start(["ros2", "bag", "record", *record_args, "-o", str(out)], env)
        assert rec.wait_for_output("recording to", 30), rec.output()
        sim = procs.start_node(
            "sim_node", env, "sim_node ready", mode="lockstep", terrain=terrain, max_steps=steps,
            wait_for_policy=90.0,
        )  # fmt: skip
        for topic in wait_topics:
            assert rec.wait_for_output(f"subscribed to {topic}", 40), (topic, rec.output())
        with RosClient(env) as ros:
            responder = Responder(ros)
            assert ros.wait_until(lambda: responder.answered >= steps, timeout=90), sim.output()
            assert sim.wait_for_output("episode over", 30), sim.output()
        procs.stop(sim)
        assert procs.stop(rec) == 0, rec.output()
    finally:
        procs.stop_all()
    return out
