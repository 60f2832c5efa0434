# What policy_node applies from policy call `step` on. Published latched (reliable, transient local) on
# /fly_g1/intervention/state by policy_node whenever it changes: when a call first gets an intervention
# (step = that call), and as soon as an intervention is known to end (after the N-th call of an N-call
# substitution, or at a clear / reset-off request: step = the last affected call + 1). An intervention thus
# acted on exactly the calls [step of the message that added it, step of the message that removed it).
# intervention_node turns the changes into INTERVENTION_START / INTERVENTION_END events on /fly_g1/events.
# header.stamp: sim time of call `step` (for an end: the last affected call's time + one policy period).
std_msgs/Header header
uint32 step
# h = 0 before every call (the study's state-reset intervention).
bool motor_state_reset
# One of depth_neg | depth_pos | depth_alt | zero_upstream | zero_motor_state | zero_input, or "" (none).
string substitution
