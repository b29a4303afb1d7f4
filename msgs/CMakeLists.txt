# ROS 2 interface package multirotor_msgs. The same folder is also the Rust
# crate of these types (Cargo.toml, src/, build.rs): CMake reads only msg/ and
# package.xml from here and ignores the rest.
cmake_minimum_required(VERSION 3.16)
project(multirotor_msgs C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

# The Rust types of these messages are this folder's own crate (Cargo.toml,
# src/, build.rs), which the nodes use with ros2-client. A rosidl_generator_rs
# (ros2_rust) in the underlay would generate a second crate of the same name
# for rclrs (share/multirotor_msgs/rust, registered as a rust_package), which
# colcon-ros-cargo then writes into the workspace's .cargo/config.toml as a
# [patch.crates-io] of every cargo build there. Leave that generator out
# unless asked for: -DMULTIROTOR_MSGS_RCLRS=ON (docs/colcon.md).
option(MULTIROTOR_MSGS_RCLRS "also generate rclrs bindings with an underlay's rosidl_generator_rs" OFF)
if(NOT MULTIROTOR_MSGS_RCLRS)
  foreach(_point rosidl_generate_idl_interfaces rosidl_generate_interfaces)
    if(DEFINED AMENT_EXTENSIONS_${_point})
      list(FILTER AMENT_EXTENSIONS_${_point} EXCLUDE REGEX "^rosidl_generator_rs:")
    endif()
  endforeach()
endif()
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

set(msg_files
  "msg/Allocation.msg"
  "msg/FaultSet.msg"
  "msg/FlightState.msg"
  "msg/MotorSpeeds.msg"
  "msg/MultirotorState.msg"
  "msg/StabilizerStatus.msg"
  "msg/DetectorStatus.msg"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces
)

# The PyPI wheels of ROS 2 (used by scripts/setup_python.sh) export their
# <pkg>__rosidl_generator_py targets with the include path of the Python that
# built the wheel (a path that does not exist here). Point such targets at the
# Python of this build. Targets whose include directories all exist (a normal
# ROS 2 install) are left exactly as they are.
if(Python3_INCLUDE_DIRS)
  foreach(_dep builtin_interfaces std_msgs geometry_msgs service_msgs)
    set(_tgt ${_dep}::${_dep}__rosidl_generator_py)
    if(TARGET ${_tgt})
      get_target_property(_incs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
      set(_stale FALSE)
      foreach(_inc IN LISTS _incs)
        if(NOT _inc MATCHES "^\\$<" AND NOT EXISTS "${_inc}")
          set(_stale TRUE)
        endif()
      endforeach()
      if(_stale)
        message(STATUS "multirotor_msgs: resetting stale Python include path of ${_tgt}")
        set_target_properties(${_tgt} PROPERTIES
          INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
      endif()
    endif()
  endforeach()
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
