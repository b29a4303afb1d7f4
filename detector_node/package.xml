<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>detector_node</name>
  <version>0.1.0</version>
  <description>Detector node: finds failed motors from what a flight controller measures (state estimate, IMU, motor commands) and publishes detected_fault_set; detector_node sweep runs the detection sweep offline.</description>
  <maintainer email="dev@multirotor.invalid">multirotor developers</maintainer>
  <license>Apache-2.0</license>

  <!-- A Rust crate (Cargo.toml beside this file), built by colcon-ros-cargo with
       cargo ament-build; it speaks DDS through ros2-client and links no ROS library.
       The interface package is a build dependency so that colcon builds it first. -->
  <depend>multirotor_msgs</depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
