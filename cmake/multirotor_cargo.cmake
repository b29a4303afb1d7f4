# The Rust packages of this repository as ament_cmake packages that share ONE
# cargo build (docs/colcon.md). Each package's CMakeLists.txt includes this
# file and calls
#
#   multirotor_cargo_package(EXECUTABLES plant_node)
#
# which runs `cargo build --workspace --bins --locked` of the whole cargo
# workspace in cargo's own target directory (CARGO_TARGET_DIR, or
# build.target-dir of a .cargo/config.toml, or <repository>/target: what
# `cargo metadata` reports), then installs the package's executables to
# lib/<package>/ (where `ros2 run` looks). The first package to run it
# compiles everything; the others find the build fresh (cargo's lock on the
# target directory makes a parallel colcon wait for it). The same command in
# the clone builds into the same directory with the same features, so a
# developer's `cargo build --workspace --bins` and `colcon build` share it.
#
# Profile: CMAKE_BUILD_TYPE Release, RelWithDebInfo or MinSizeRel build
# cargo's `release` profile (target/release); anything else, colcon's default
# included, the `dev` profile (target/debug).
cmake_minimum_required(VERSION 3.19)  # string(JSON)

set(MULTIROTOR_CARGO_WORKSPACE "${CMAKE_CURRENT_LIST_DIR}/.." CACHE INTERNAL "")
get_filename_component(MULTIROTOR_CARGO_WORKSPACE "${MULTIROTOR_CARGO_WORKSPACE}" ABSOLUTE)

function(multirotor_cargo_package)
  cmake_parse_arguments(ARG "" "" "EXECUTABLES" ${ARGN})
  if(NOT ARG_EXECUTABLES)
    message(FATAL_ERROR "multirotor_cargo_package: no EXECUTABLES")
  endif()
  find_program(MULTIROTOR_CARGO cargo HINTS "$ENV{CARGO_HOME}/bin" "$ENV{HOME}/.cargo/bin")
  if(NOT MULTIROTOR_CARGO)
    message(FATAL_ERROR "cargo not found: install Rust (rustup, 1.88 or newer; docs/colcon.md)")
  endif()
  set(manifest "${MULTIROTOR_CARGO_WORKSPACE}/Cargo.toml")

  # where cargo puts its build, exactly as cargo resolves it
  execute_process(
    COMMAND "${MULTIROTOR_CARGO}" metadata --format-version 1 --no-deps --manifest-path "${manifest}"
    WORKING_DIRECTORY "${MULTIROTOR_CARGO_WORKSPACE}"
    OUTPUT_VARIABLE metadata
    RESULT_VARIABLE status)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "cargo metadata failed for ${manifest}")
  endif()
  string(JSON target_dir GET "${metadata}" target_directory)

  if(CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo|MinSizeRel)$")
    set(profile_args --release)
    set(profile_dir release)
  else()
    set(profile_args)
    set(profile_dir debug)
  endif()
  message(STATUS "${PROJECT_NAME}: cargo build --workspace --bins ${profile_args} into ${target_dir}/${profile_dir}")

  # colcon must not crawl the target directory when it is inside the source
  # tree (it is, by default)
  file(MAKE_DIRECTORY "${target_dir}")
  file(TOUCH "${target_dir}/COLCON_IGNORE")

  # always run: cargo decides what is out of date
  add_custom_target(${PROJECT_NAME}_cargo_build ALL
    COMMAND "${MULTIROTOR_CARGO}" build --workspace --bins --locked ${profile_args}
            --manifest-path "${manifest}"
    WORKING_DIRECTORY "${MULTIROTOR_CARGO_WORKSPACE}"
    USES_TERMINAL
    VERBATIM)
  foreach(exe IN LISTS ARG_EXECUTABLES)
    install(PROGRAMS "${target_dir}/${profile_dir}/${exe}" DESTINATION "lib/${PROJECT_NAME}")
  endforeach()
endfunction()
