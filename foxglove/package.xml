<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>multirotor_foxglove</name>
  <version>0.1.0</version>
  <description>A Foxglove WebSocket bridge for the multirotor's nodes, on the Foxglove SDK: every topic as a cdr/ros2msg channel, the time capability from /clock, client publishing of goal_pose and fault_set, the land service; accepts the subprotocols foxglove.websocket.v1 and foxglove.sdk.v1 (docs/foxglove.md).</description>
  <maintainer email="dev@multirotor.invalid">multirotor developers</maintainer>
  <license>Apache-2.0</license>

  <!-- A Rust crate (Cargo.toml beside this file), built by CMakeLists.txt with the
       one cargo build of the repository's workspace (docs/colcon.md); it speaks DDS
       through ros2-client and links no ROS library. It does not depend on the
       interface package multirotor_msgs, neither to build nor to run (the crate
       carries its own Rust types of the messages), so colcon builds the two side
       by side; multirotor_launch brings multirotor_msgs for rclpy and ros2 tools. -->
  <buildtool_depend>ament_cmake</buildtool_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
