# unitree_hg: the low-level G1 interface (LowCmd, LowState and their parts) for fly_g1's PyPI ROS 2 Jazzy
# set-up. The field lists follow the message definitions of Unitree's unitree_ros2 (BSD-3-Clause), package
# unitree_hg, so the same type names and CDR layout reach unitree_mujoco and the robot; they were written
# here from that field list, not copied.
cmake_minimum_required(VERSION 3.8)
project(unitree_hg)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MotorCmd.msg"
  "msg/LowCmd.msg"
  "msg/IMUState.msg"
  "msg/MotorState.msg"
  "msg/LowState.msg"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
