# One motor's state (unitree_hg, field list as in unitree_ros2; licence: ../LICENSE-NOTE.md).
uint8 mode
float32 q           # position [rad]
float32 dq          # velocity [rad/s]
float32 ddq         # acceleration [rad/s^2]
float32 tau_est     # estimated torque [N m]
int16[2] temperature
float32 vol         # supply voltage [V]
uint32[2] sensor
uint32 motorstate
uint32[4] reserve
