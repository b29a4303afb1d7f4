#!/usr/bin/env bash
# This repository as a citizen of a ROS 2 workspace (docs/colcon.md): runs the
# README's recipe in a throw-away colcon workspace, the repository under src/
# and the pip ROS 2 wheels of .venv as underlay (what /opt/ros/<distro> is on
# a ROS 2 install), and checks what a ROS 2 user relies on:
#   - colcon sees exactly multirotor_msgs and the Rust packages (every
#     workspace member with executables but the tools), all ament_cmake,
#     with and without colcon-cargo/colcon-ros-cargo installed;
#   - a plain `colcon build` builds them, the Rust ones with ONE cargo build
#     of the workspace in cargo's own target directory
#     (cmake/multirotor_cargo.cmake): after scripts/test.sh's
#     `cargo build --workspace --bins` it compiles and relinks nothing (the
#     build's environment is a clean one but for the toolchain's variables,
#     among them a RUSTC_WORKSPACE_WRAPPER and CLIPPY_ARGS if set: test.sh
#     builds with clippy-driver as that wrapper, and cargo counts the wrapper
#     as part of a build, as a user's colcon inherits the user's);
#   - through ament_index_python (PyPI has no `ros2` CLI): every package in
#     the index at install/<pkg>, each executable at lib/<pkg>/<exe> (where
#     `ros2 run` looks), install/setup.sh gives a shell where rclpy imports
#     multirotor_msgs from the colcon install and the installed
#     `plant_node simulate --json` runs;
#   - inside scripts/netns: the installed nodes over DDS seen from rclpy, and
#     the installed launcher, which finds the installed nodes.
#
# Needs scripts/setup_python.sh first (the venv). Installs on first use the
# pinned colcon of scripts/requirements-colcon.txt into .venv. Run by
# scripts/test.sh after the cargo build; on its own it also works, but then
# the colcon build compiles whatever target/debug lacks.
#
# MEASURE=1 scripts/colcon_check.sh: instead of checking, time the README's
# recipe from nothing (`colcon build` in a fresh workspace holding a fresh
# clone) against one `cargo build --workspace --bins --locked` in another
# fresh clone, one after the other, same (dev) profile; docs/colcon.md has
# the figures. Two full builds: 2 x 4 minutes or more on 2 cores.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
VENV=$ROOT/.venv
REQ=$ROOT/scripts/requirements-colcon.txt
# outside the repository, as in a real workspace
WS=$(mktemp -d "${TMPDIR:-/tmp}/multirotor_colcon_ws.XXXXXX")
PY=$VENV/bin/python
now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
T0=$(now_ms)

log() { echo "colcon_check: $*" >&2; }
die() { log "FAILED: $*"; log "left ${WS:-nothing} for inspection"; exit 1; }
since() { local ms=$(( $(now_ms) - $1 )); printf '%d.%d' $((ms / 1000)) $((ms % 1000 / 100)); }
load() { cut -d' ' -f1-3 /proc/loadavg; }

[ -x "$PY" ] || die "no $VENV: run scripts/setup_python.sh first"

# --- 1. tools ------------------------------------------------------------------
req_hash=$(sha256sum "$REQ" | cut -d' ' -f1)
if [ "$(cat "$VENV/.requirements-colcon.sha256" 2>/dev/null || true)" != "$req_hash" ]; then
    log "installing colcon ($REQ) into .venv"
    "$PY" -m pip install --quiet --no-input --no-deps -r "$REQ"
    echo "$req_hash" > "$VENV/.requirements-colcon.sha256"
fi
# colcon-cargo and colcon-ros-cargo are installed for one check (what a
# ros2_rust user's colcon sees); a ROS 2 install's colcon has neither, so the
# recipe's runs block every extension they bring
COLCON_PLAIN="COLCON_EXTENSION_BLOCKLIST=$("$PY" scripts/colcon_check.py blocklist)"

# --- 2. the packages -------------------------------------------------------------
trap 'log "left $WS for inspection"' ERR
mkdir -p "$WS/check"
touch "$WS/check/COLCON_IGNORE"
SPEC=$WS/check/packages
cargo metadata --no-deps --format-version 1 --locked --offline | "$PY" scripts/colcon_check.py packages > "$SPEC"
RUST_PKGS=$(cut -d' ' -f1 "$SPEC" | tr '\n' ' ')
log "Rust packages: $RUST_PKGS"

# --- 3. the throw-away workspace ---------------------------------------------------
# src/multirotor -> this repository: the user's `git clone` into src/, here
# with the target directory scripts/test.sh built. Nothing else is prepared
# (no build/, no cargo settings, no colcon arguments).
mkdir -p "$WS/src"
ln -s "$ROOT" "$WS/src/multirotor"
# The underlay, as /opt/ros/<distro>/setup.sh would be: the wheels of .venv
# and nothing of this repository's own install/.
cat > "$WS/underlay.sh" <<EOF
. "$VENV/bin/activate"
for _d in "$VENV"/lib/python3.11/site-packages/ros_*.libs "$VENV/lib"; do
    LD_LIBRARY_PATH="\$_d\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
done
export LD_LIBRARY_PATH _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
export ROS_VERSION=2 ROS_PYTHON_VERSION=3 ROS_DISTRO=kilted RMW_IMPLEMENTATION=rmw_fastrtps_cpp
unset _d
EOF
# a clean environment: nothing of a sourced install/setup.sh leaks in
clean_env=(env -i "HOME=$HOME" "PATH=$PATH" "USER=${USER:-root}" "TERM=${TERM:-dumb}")
for v in CARGO_HOME RUSTUP_HOME RUSTUP_TOOLCHAIN RUSTC_WORKSPACE_WRAPPER CLIPPY_ARGS TMPDIR CI MULTIROTOR_NETNS; do
    if [ -n "${!v:-}" ]; then clean_env+=("$v=${!v}"); fi
done
in_ws() { "${clean_env[@]}" "$COLCON_PLAIN" bash -c ". '$WS/underlay.sh' && cd '$WS' && $1"; }
in_install() { "${clean_env[@]}" "$COLCON_PLAIN" bash -c ". '$WS/underlay.sh' && . '$WS/install/setup.sh' && cd '$WS' && $1"; }

if [ "${MEASURE:-0}" = 1 ]; then
    # the README's recipe from nothing against one cargo build of the same
    # profile (dev, colcon's default), each in a fresh clone; cargo's
    # download cache (~/.cargo/registry) is warm for both; the cargo clone
    # is under check/, which colcon does not crawl
    rm "$WS/src/multirotor"
    git clone -q --no-hardlinks "$ROOT" "$WS/src/multirotor"
    git clone -q --no-hardlinks "$ROOT" "$WS/check/cargo_clone"
    log "measuring at $(git -C "$ROOT" rev-parse --short HEAD); load $(load) on $(nproc) CPUs"
    t=$(now_ms)
    in_ws "colcon build" > "$WS/check/measure_colcon.log" 2>&1 \
        || { tail -40 "$WS/check/measure_colcon.log"; die "colcon build failed"; }
    colcon_s=$(since "$t")
    grep -E '^(Starting|Finished|Failed|Summary)' "$WS/check/measure_colcon.log" >&2 || true
    log "colcon build (fresh workspace, dev profile): ${colcon_s} s; load after $(load)"
    t=$(now_ms)
    (cd "$WS/check/cargo_clone" && cargo build --workspace --bins --locked) > "$WS/check/measure_cargo.log" 2>&1 \
        || { tail -40 "$WS/check/measure_cargo.log"; die "cargo build failed"; }
    cargo_s=$(since "$t")
    log "cargo build --workspace --bins --locked (fresh clone, dev profile): ${cargo_s} s; load after $(load)"
    log "colcon / cargo: $(awk "BEGIN { printf \"%.2f\", $colcon_s / $cargo_s }")"
    trap - ERR
    rm -rf "$WS"
    exit 0
fi

in_ws "colcon list" > "$WS/check/list"
# shellcheck disable=SC2086
"$PY" scripts/colcon_check.py listed "$WS" multirotor_msgs $RUST_PKGS < "$WS/check/list"
# a ros2_rust user's colcon (colcon-cargo, colcon-ros-cargo) sees the same
"${clean_env[@]}" bash -c ". '$WS/underlay.sh' && cd '$WS' && colcon list" > "$WS/check/list_cargo"
# shellcheck disable=SC2086
"$PY" scripts/colcon_check.py listed "$WS" multirotor_msgs $RUST_PKGS < "$WS/check/list_cargo"

# --- 4. colcon build: the README's recipe -------------------------------------------
stamp() { for pkg in $RUST_PKGS; do while read -r exe; do stat -c '%n %Y.%y' "target/debug/$exe" 2>/dev/null || echo "target/debug/$exe missing"; done < <(grep "^$pkg " "$SPEC" | cut -d' ' -f2- | tr ' ' '\n'); done; }
before=$(stamp)
t_build=$(now_ms)
in_ws "colcon build" > "$WS/check/build.log" 2>&1 \
    || { grep -v '^{"packages"' "$WS/check/build.log" | tail -n 60; die "colcon build failed"; }
build_s=$(since "$t_build")
grep -E '^(Starting|Finished|Failed|Aborted|Summary)' "$WS/check/build.log" || true
log "colcon build: ${build_s} s"
compiled=$(grep -cE '^ +Compiling [A-Za-z0-9_-]+ v[0-9]' "$WS/check/build.log" || true)
if grep -q "missing" <<<"$before"; then
    log "target/debug lacked binaries before the colcon build: freshness not checked ($compiled crates compiled)"
elif [ "$(stamp)" != "$before" ] || [ "$compiled" != 0 ]; then
    die "colcon build compiled $compiled crates or relinked binaries of target/debug: its cargo build is not scripts/test.sh's cargo build --workspace --bins --locked (profile, features, environment)"
else
    log "ok: colcon build's cargo found target/debug fresh (nothing compiled, no binary relinked)"
fi

# --- 5. the install -------------------------------------------------------------------
[ -f "$WS/install/setup.bash" ] || die "no install/setup.bash"
in_install "python '$ROOT/scripts/colcon_check.py' index '$WS' '$SPEC'"
in_install "exec '$ROOT/scripts/netns' python '$ROOT/scripts/colcon_check.py' smoke '$WS' '$SPEC'"

# --- 6. an underlay with ros2_rust's rosidl_generator_rs ------------------------------
# would generate a second multirotor_msgs crate. A stand-in registered the way
# the real one is (member of rosidl_generator_packages in the ament index, an
# extension of rosidl_generate_idl_interfaces) must run only when asked for
# with -DMULTIROTOR_MSGS_RCLRS=ON (CMake configure only).
FAKE=$WS/check/fake_rs
mkdir -p "$FAKE/share/ament_index/resource_index/rosidl_generator_packages" \
    "$FAKE/share/ament_index/resource_index/packages" "$FAKE/share/rosidl_generator_rs/cmake"
touch "$FAKE/share/ament_index/resource_index/rosidl_generator_packages/rosidl_generator_rs" \
    "$FAKE/share/ament_index/resource_index/packages/rosidl_generator_rs"
printf '%s\n' 'set(rosidl_generator_rs_FOUND TRUE)' \
    'ament_register_extension("rosidl_generate_idl_interfaces" "rosidl_generator_rs" "rosidl_generator_rs_generate_interfaces.cmake")' \
    > "$FAKE/share/rosidl_generator_rs/cmake/rosidl_generator_rsConfig.cmake"
printf '%s\n' 'message(STATUS "STAND-IN rosidl_generator_rs ran for ${PROJECT_NAME}")' \
    > "$FAKE/share/rosidl_generator_rs/cmake/rosidl_generator_rs_generate_interfaces.cmake"
for opt in OFF ON; do
    in_ws "export AMENT_PREFIX_PATH='$FAKE':\$AMENT_PREFIX_PATH CMAKE_PREFIX_PATH='$FAKE':\$CMAKE_PREFIX_PATH && cmake -S '$ROOT/msgs' -B '$WS/check/rs_$opt' -DBUILD_TESTING=OFF -DMULTIROTOR_MSGS_RCLRS=$opt -DPython3_EXECUTABLE='$PY'" \
        > "$WS/check/rs_$opt.log" 2>&1 \
        || { tail -30 "$WS/check/rs_$opt.log"; die "configuring msgs/ with a rosidl_generator_rs stand-in failed"; }
done
grep -q "STAND-IN rosidl_generator_rs ran for multirotor_msgs" "$WS/check/rs_ON.log" \
    || die "the rosidl_generator_rs stand-in was not picked up even with -DMULTIROTOR_MSGS_RCLRS=ON"
if grep -q "STAND-IN rosidl_generator_rs" "$WS/check/rs_OFF.log"; then
    die "msgs/CMakeLists.txt ran an underlay's rosidl_generator_rs by default (a second multirotor_msgs crate)"
fi
log "ok: an underlay's rosidl_generator_rs runs for multirotor_msgs only with -DMULTIROTOR_MSGS_RCLRS=ON"

log "done in $(since "$T0") s (colcon build ${build_s} s)"
trap - ERR
rm -rf "$WS"
