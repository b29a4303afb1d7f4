<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>multirotor_launch</name>
  <version>0.1.0</version>
  <description>Starts plant_node, allocator_node and stabilizer_node, flies the default motor-failure scenario over DDS and prints a summary.</description>
  <maintainer email="dev@multirotor.invalid">multirotor developers</maintainer>
  <license>Apache-2.0</license>

  <!-- A Rust crate (Cargo.toml beside this file), built by colcon-ros-cargo with
       cargo ament-build; it speaks DDS through ros2-client and links no ROS library.
       The interface package is a build dependency so that colcon builds it first. -->
  <depend>multirotor_msgs</depend>
  <!-- started from lib/<pkg>/ of AMENT_PREFIX_PATH -->
  <exec_depend>plant_node</exec_depend>
  <exec_depend>allocator_node</exec_depend>
  <exec_depend>stabilizer_node</exec_depend>
  <exec_depend>multirotor_bag</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
