# The G1 low-level state, DDS topic rt/lowstate (unitree_hg, field list as in unitree_ros2; licence:
# ../LICENSE-NOTE.md). Slots 0-28 of motor_state: the body joints in SDK order; 29-34 unused.
uint32[2] version
uint8 mode_pr
uint8 mode_machine
uint32 tick                  # advances while the robot's controller runs (1 per ms)
IMUState imu_state
MotorState[35] motor_state
uint8[40] wireless_remote
uint32[4] reserve
uint32 crc
