"""QoS profiles shared by the simulator-side nodes (sim_node, unitree_sim_node, unitree_bridge)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""Event topics: every event of the episode reaches late subscribers."""
LATCHED_LAST = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""/cmd_vel: the condition's command reaches late subscribers."""
