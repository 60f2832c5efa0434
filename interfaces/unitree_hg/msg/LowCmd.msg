# The G1 low-level command, DDS topic rt/lowcmd (unitree_hg, field list as in unitree_ros2; licence:
# ../LICENSE-NOTE.md). Slots 0-28: the body joints in SDK order; 29-34 unused. crc: Unitree's CRC-32 of the
# message packed as its C struct, every 32-bit word but this one (fly_g1_sim/unitree/crc.py).
uint8 mode_pr                 # 0: pitch/roll (serial) ankle mode
uint8 mode_machine            # copied from LowState.mode_machine
MotorCmd[35] motor_cmd
uint32[4] reserve
uint32 crc
