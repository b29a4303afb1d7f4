# ROS 2 package multirotor_foxglove: the Rust crate beside this file, built by the one cargo
# build of the repository's workspace that every Rust package shares
# (cmake/multirotor_cargo.cmake, docs/colcon.md).
cmake_minimum_required(VERSION 3.19)
project(multirotor_foxglove NONE)
find_package(ament_cmake REQUIRED)
include("${CMAKE_CURRENT_SOURCE_DIR}/../cmake/multirotor_cargo.cmake")
multirotor_cargo_package(EXECUTABLES multirotor_foxglove)
ament_package()
