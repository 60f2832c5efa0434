# Episode and intervention events, published by sim_node and intervention_node.
uint8 RESET=0
uint8 TERMINATION=1
uint8 SUCCESS=2
uint8 INSUFFICIENT_PROGRESS=3
uint8 INTERVENTION_START=4
uint8 INTERVENTION_END=5

std_msgs/Header header
uint8 kind
# Termination type (height | orientation | domain), intervention name, or free text.
string reason
string terrain
float64 speed
float64 yaw_offset
uint32 seed
# Policy call index and sim time [s] at which the event happened.
uint32 step
float64 time
