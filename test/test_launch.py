"""`ros2 launch` (fly_g1's own verb) of the graph: when a node's exit ends the whole graph."""

from __future__ import annotations

import signal

import pytest


@pytest.mark.parametrize("code", [0, -signal.SIGINT, 130])
def test_a_clean_exit_is_no_failure(code: int) -> None:
    from fly_g1_sim.cli.verbs.launch import exit_ends_graph, failed

    assert not failed(code) and not exit_ends_graph({"name": "policy_node"}, code)


@pytest.mark.parametrize("code", [1, 2, -signal.SIGSEGV, -signal.SIGKILL])
def test_any_node_that_fails_ends_the_graph(code: int) -> None:
    from fly_g1_sim.cli.verbs.launch import exit_ends_graph, failed

    assert failed(code) and exit_ends_graph({"name": "policy_node"}, code)


def test_a_required_node_ends_the_graph_when_it_exits_at_all() -> None:
    from fly_g1_sim.cli.verbs.launch import exit_ends_graph

    assert exit_ends_graph({"name": "sim_node", "required": True}, 0)


@pytest.mark.ros
def test_a_graph_whose_policy_cannot_load_its_checkpoint_fails(ros_env, procs, tmp_path) -> None:
    """A truncated checkpoint: policy_node exits with its error and the launch ends, with status 1,
    instead of leaving a lockstep sim without a policy."""
    from fly_g1_sim.config import repo_root

    bad = tmp_path / "truncated.onnx"
    bad.write_bytes((repo_root() / "models" / "t_graph.onnx").read_bytes()[:4096])
    graph = str(repo_root() / "launch" / "graph.launch.py")
    launch = procs.start(["ros2", "launch", "fly_g1_sim", graph, f"checkpoint:={bad}"], ros_env)
    try:
        code = launch.proc.wait(timeout=90)
    except Exception:
        pytest.fail(f"the launch stayed up without its policy\n{launch.output()[-3000:]}")
    out = launch.output()
    assert code == 1, out[-3000:]
    assert "[policy_node] policy_node: error:" in out, out[-3000:]
    assert "policy_node failed: shutting the graph down" in out, out[-3000:]
