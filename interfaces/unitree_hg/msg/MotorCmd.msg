# One motor's command (unitree_hg, field list as in unitree_ros2; licence: ../LICENSE-NOTE.md).
# The motor applies tau + kp (q - q_meas) + kd (dq - dq_meas) [N m] while mode is 1.
uint8 mode      # 1 enable, 0 disable (no torque)
float32 q       # target position [rad]
float32 dq      # target velocity [rad/s]
float32 tau     # feed-forward torque [N m]
float32 kp      # position gain [N m/rad]
float32 kd      # velocity gain [N m s/rad]
uint32 reserve
