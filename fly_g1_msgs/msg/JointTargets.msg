# Joint position targets for the 29 actuated joints of the G1, SDK (actuator) order.
# header.stamp is the sim time of the observation these targets answer.
std_msgs/Header header
# Policy call index (0-based) that produced these targets; the simulator's lockstep mode matches it.
uint32 step
# Joint names, exactly the 29 SDK-order names of sensor_msgs/JointState on /joint_states.
string[] name
# Target joint positions q* [rad], one per name.
float64[] position
# Optional per-joint servo gains; empty means the simulator's configured gains.
float64[] kp
float64[] kd
