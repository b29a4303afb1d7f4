#!/usr/bin/env bash
# This repository as a citizen of a ROS 2 workspace (docs/colcon.md): builds a
# throw-away colcon workspace, target/colcon_ws/, with the repository under
# src/ and the pip ROS 2 wheels of .venv as underlay (what /opt/ros/<distro>
# is on a ROS 2 install), and checks what a ROS 2 user relies on:
#   - colcon sees exactly multirotor_msgs (ament_cmake) and the ament_cargo
#     packages (every workspace member with executables but the tools);
#   - colcon build builds them; the Rust ones with the SHARED cargo target
#     directory target/ (same profile and features as scripts/test.sh's
#     `cargo build --workspace --bins`), so nothing is compiled again;
#   - through ament_index_python (PyPI has no `ros2` CLI): every package in
#     the index at install/<pkg>, each executable at lib/<pkg>/<exe> (where
#     `ros2 run` looks), install/setup.sh gives a shell where rclpy imports
#     multirotor_msgs from the colcon install and the installed
#     `plant_node simulate --json` runs;
#   - inside scripts/netns: the installed nodes over DDS seen from rclpy, and
#     the installed launcher, which finds the installed nodes;
#   - colcon-ros-cargo's .cargo/config.toml ([patch.crates-io] for the Rust
#     packages it installed) does not break the plain cargo build.
#
# Needs scripts/setup_python.sh first (the venv). Installs on first use: the
# pinned colcon of scripts/requirements-colcon.txt into .venv, and
# cargo-ament-build from crates.io into ~/.cargo/bin. Run by scripts/test.sh
# after the cargo build; on its own it also works, but then colcon's cargo
# builds whatever target/debug lacks.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
VENV=$ROOT/.venv
REQ=$ROOT/scripts/requirements-colcon.txt
CARGO_AMENT_BUILD=0.1.11
# outside the repository, as in a real workspace (cargo must not find this
# repository's Cargo.toml above the installed Rust sources)
WS=$(mktemp -d "${TMPDIR:-/tmp}/multirotor_colcon_ws.XXXXXX")
PY=$VENV/bin/python
now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
T0=$(now_ms)

log() { echo "colcon_check: $*" >&2; }
die() { log "FAILED: $*"; log "left ${WS:-nothing} for inspection"; exit 1; }
since() { local ms=$(( $(now_ms) - $1 )); printf '%d.%d' $((ms / 1000)) $((ms % 1000 / 100)); }

[ -x "$PY" ] || die "no $VENV: run scripts/setup_python.sh first"

# --- 1. tools ------------------------------------------------------------------
req_hash=$(sha256sum "$REQ" | cut -d' ' -f1)
if [ "$(cat "$VENV/.requirements-colcon.sha256" 2>/dev/null || true)" != "$req_hash" ]; then
    log "installing colcon ($REQ) into .venv"
    "$PY" -m pip install --quiet --no-input --no-deps -r "$REQ"
    echo "$req_hash" > "$VENV/.requirements-colcon.sha256"
fi
if ! cargo install --list | grep -qxF "cargo-ament-build v$CARGO_AMENT_BUILD:"; then
    log "installing cargo-ament-build $CARGO_AMENT_BUILD from crates.io"
    cargo install --locked --quiet --version "$CARGO_AMENT_BUILD" cargo-ament-build
fi
cargo ament-build --help >/dev/null || die "cargo ament-build does not run"

# --- 2. the packages -------------------------------------------------------------
trap 'log "left $WS for inspection"' ERR
mkdir -p "$WS/check" "$WS/build"
touch "$WS/check/COLCON_IGNORE" "$WS/build/COLCON_IGNORE"
SPEC=$WS/check/packages
cargo metadata --no-deps --format-version 1 --locked --offline | "$PY" scripts/colcon_check.py packages > "$SPEC"
RUST_PKGS=$(cut -d' ' -f1 "$SPEC" | tr '\n' ' ')
log "ament_cargo packages: $RUST_PKGS"

# --- 3. the throw-away workspace ---------------------------------------------------
# src/multirotor -> this repository. colcon-cargo identifies the cargo
# workspace at the root and takes its members from Cargo.toml (the root
# itself is no package, so colcon does not crawl below it: build/, install/,
# .venv/, target/ are never seen); the libraries and tools carry COLCON_IGNORE.
# build/<pkg> -> target/: the one shared cargo target directory (colcon-ros-
# cargo passes `--target-dir build/<pkg>` to cargo ament-build, which also
# looks for the binaries there), hence the sequential executor.
mkdir -p "$WS/src" "$WS/build"
ln -s "$ROOT" "$WS/src/multirotor"
touch "$ROOT/target/COLCON_IGNORE"
for pkg in $RUST_PKGS; do ln -s "$ROOT/target" "$WS/build/$pkg"; done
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
for v in CARGO_HOME RUSTUP_HOME RUSTUP_TOOLCHAIN TMPDIR CI MULTIROTOR_NETNS; do
    if [ -n "${!v:-}" ]; then clean_env+=("$v=${!v}"); fi
done
in_ws() { "${clean_env[@]}" bash -c ". '$WS/underlay.sh' && cd '$WS' && $1"; }
in_install() { "${clean_env[@]}" bash -c ". '$WS/underlay.sh' && . '$WS/install/setup.sh' && cd '$WS' && $1"; }

in_ws "colcon list" > "$WS/check/list"
# shellcheck disable=SC2086
"$PY" scripts/colcon_check.py listed "$WS" multirotor_msgs $RUST_PKGS < "$WS/check/list"

# --- 4. colcon build ----------------------------------------------------------------
# --cargo-args: `--workspace --bins` gives every dependency the features of
# test.sh's build (a single package would unify fewer and rebuild them);
# `--config` makes cargo read colcon-ros-cargo's .cargo/config.toml, which
# cargo finds by itself only in a real workspace where src/ holds the clone.
stamp() { for pkg in $RUST_PKGS; do while read -r exe; do stat -c '%n %Y.%y' "target/debug/$exe" 2>/dev/null || echo "target/debug/$exe missing"; done < <(grep "^$pkg " "$SPEC" | cut -d' ' -f2- | tr ' ' '\n'); done; }
before=$(stamp)
t_build=$(now_ms)
in_ws "colcon build --executor sequential \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE='$PY' \
    --cargo-args --workspace --bins --locked --config '$WS/.cargo/config.toml'" \
    > "$WS/check/build.log" 2>&1 || { grep -v '^{"packages"' "$WS/check/build.log" | tail -n 60; die "colcon build failed"; }
build_s=$(since "$t_build")
grep -E '^(Starting|Finished|Failed|Aborted|Summary)' "$WS/check/build.log" || true
log "colcon build: ${build_s} s"
if grep -q "missing" <<<"$before"; then
    log "target/debug lacked binaries before the colcon build: freshness not checked"
elif [ "$(stamp)" != "$before" ]; then
    die "colcon's cargo relinked binaries of target/debug: the target directory is not shared with the same profile and features as cargo build --workspace --bins"
else
    log "ok: colcon's cargo found the shared target directory fresh (no binary relinked)"
fi
# colcon-ros-cargo patches crates-io with every rust_packages resource of the
# environment; ours register none ([package.metadata.ros-env] in Cargo.toml)
no_patches() {
    if grep -v -x -e '' -e '\[patch.crates-io\]' "$WS/.cargo/config.toml" >&2; then
        die "colcon-ros-cargo wrote patches into $WS/.cargo/config.toml ($1)"
    fi
    log "ok: colcon-ros-cargo's .cargo/config.toml: an empty [patch.crates-io] ($1)"
}
no_patches "first build"
# a user's plain cargo build inside such a workspace reads that file
cargo build --workspace --bins --locked --offline --quiet --config "$WS/.cargo/config.toml" \
    || die "cargo build with colcon-ros-cargo's .cargo/config.toml fails"
if [ "$(stamp)" != "$before" ] && ! grep -q "missing" <<<"$before"; then
    die "the plain cargo build with colcon-ros-cargo's .cargo/config.toml relinked binaries"
fi
log "ok: plain cargo build --workspace --bins with colcon-ros-cargo's .cargo/config.toml: fresh"

# --- 5. the install -------------------------------------------------------------------
[ -f "$WS/install/setup.bash" ] || die "no install/setup.bash"
in_install "python '$ROOT/scripts/colcon_check.py' index '$WS' '$SPEC'"
in_install "exec '$ROOT/scripts/netns' python '$ROOT/scripts/colcon_check.py' smoke '$WS' '$SPEC'"

# a rebuild from a shell with the overlay sourced (as with `source
# ~/ws/install/setup.bash` in ~/.bashrc): the installed packages are in the
# environment's ament index now, and must still not be patched in
in_install "colcon build --executor sequential --packages-skip multirotor_msgs \
    --cargo-args --workspace --bins --locked --config '$WS/.cargo/config.toml'" \
    > "$WS/check/rebuild.log" 2>&1 || { grep -v '^{"packages"' "$WS/check/rebuild.log" | tail -n 40; die "colcon build from a shell with install/setup.sh sourced failed"; }
no_patches "rebuild with install/setup.sh sourced"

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
