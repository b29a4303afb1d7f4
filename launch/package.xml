<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>multirotor_launch</name>
  <version>0.1.0</version>
  <description>Starts plant_node, allocator_node and stabilizer_node, flies the default motor-failure scenario over DDS and prints a summary.</description>
  <maintainer email="dev@multirotor.invalid">multirotor developers</maintainer>
  <license>Apache-2.0</license>

  <!-- A Rust crate (Cargo.toml beside this file), built by CMakeLists.txt with the
       one cargo build of the repository's workspace (docs/colcon.md); it speaks DDS
       through ros2-client and links no ROS library. The interface package is no build
       dependency (the crates carry their own Rust types of the messages); it is here
       for rclpy and the ros2 tools next to the nodes. -->
  <buildtool_depend>ament_cmake</buildtool_depend>
  <exec_depend>multirotor_msgs</exec_depend>
  <!-- started from lib/<pkg>/ of AMENT_PREFIX_PATH -->
  <exec_depend>plant_node</exec_depend>
  <exec_depend>allocator_node</exec_depend>
  <exec_depend>stabilizer_node</exec_depend>
  <exec_depend>detector_node</exec_depend>
  <exec_depend>multirotor_bag</exec_depend>
  <exec_depend>multirotor_foxglove</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
