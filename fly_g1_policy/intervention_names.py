"""ROS names of the intervention interface (shared by intervention_node, policy_node and tests).

Public (served by intervention_node, what users call)::

    /fly_g1/intervention/motor_state_reset   std_srvs/srv/SetBool
    /fly_g1/intervention/substitute          fly_g1_msgs/srv/Substitute
    /fly_g1/intervention/probe               fly_g1_msgs/srv/Probe

Internal (served by policy_node; intervention_node forwards each public request to its twin)::

    /fly_g1/policy/motor_state_reset, /fly_g1/policy/substitute, /fly_g1/policy/probe

policy_node publishes what it applies on /fly_g1/intervention/state (fly_g1_msgs/msg/InterventionState,
latched); intervention_node publishes the INTERVENTION_START / INTERVENTION_END events on /fly_g1/events.
"""

from __future__ import annotations

SRV_MOTOR_STATE_RESET = "/fly_g1/intervention/motor_state_reset"
SRV_SUBSTITUTE = "/fly_g1/intervention/substitute"
SRV_PROBE = "/fly_g1/intervention/probe"

POLICY_SRV_MOTOR_STATE_RESET = "/fly_g1/policy/motor_state_reset"
POLICY_SRV_SUBSTITUTE = "/fly_g1/policy/substitute"
POLICY_SRV_PROBE = "/fly_g1/policy/probe"
