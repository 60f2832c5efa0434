<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>unitree_hg</name>
  <version>0.1.0</version>
  <description>unitree_hg LowCmd / LowState (the Unitree G1 low-level DDS interface) for fly_g1's PyPI-only ROS 2 Jazzy set-up. Field lists as in Unitree's unitree_ros2 message definitions (BSD-3-Clause); see LICENSE-NOTE.md.</description>
  <maintainer email="maintainers@fly-g1.dev">fly_g1 maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
