"""intervention_node: placeholder; starts, declares its parameters (config/intervention.yaml), spins.

The issue that owns this node makes it real; until then it does nothing else.
"""

from __future__ import annotations

from fly_g1_sim.nodes.base import declare_parameters, run_node, usage

NAME = "intervention_node"
DESCRIPTION = (
    "intervention node of the fly_g1 graph (not implemented yet: starts, declares parameters, spins)."
)


def make_node():
    from rclpy.node import Node

    node = Node(NAME)
    values = declare_parameters(node, "intervention", NAME)
    node.get_logger().info(f"{NAME} started with {values} (placeholder: no function yet)")
    return node


def main(argv: list[str] | None = None) -> int:
    return run_node(NAME, make_node, lambda: usage(NAME, DESCRIPTION, "intervention", NAME), argv)
