# tf2_msgs/msg/TFMessage for the PyPI ROS 2 Jazzy set-up, where no tf2_msgs wheel exists. A full ROS 2
# install ships the real package; its definition is the same field list.
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
