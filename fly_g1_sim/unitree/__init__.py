"""Unitree's low-level G1 interface (unitree_hg LowCmd / LowState) without ROS: the packed command layout,
its CRC, the bridge's safety state machine and the strict simulated robot's command checks."""
