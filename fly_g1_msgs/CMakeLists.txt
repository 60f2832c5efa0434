cmake_minimum_required(VERSION 3.8)
project(fly_g1_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/JointTargets.msg"
  "msg/CoreState.msg"
  "msg/EpisodeEvent.msg"
  "msg/InterventionState.msg"
  "srv/Reset.srv"
  "srv/Substitute.srv"
  "srv/Probe.srv"
  "srv/StepSimulation.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
