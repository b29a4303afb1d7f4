# ROS 2 package plant_node: the Rust crate beside this file, built by the one cargo
# build of the repository's workspace that every Rust package shares
# (cmake/multirotor_cargo.cmake, docs/colcon.md).
cmake_minimum_required(VERSION 3.19)
project(plant_node NONE)
find_package(ament_cmake REQUIRED)
include("${CMAKE_CURRENT_SOURCE_DIR}/../cmake/multirotor_cargo.cmake")
multirotor_cargo_package(EXECUTABLES plant_node)
ament_package()
