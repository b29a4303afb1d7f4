#!/usr/bin/env bash
# The project's test command (README, second command; .ci/run calls it).
# On a fresh machine it installs what it needs: the Python venv with the ROS 2
# Kilted wheels and pip's cmake, the multirotor_msgs interface package, the Rust
# build. Then: rustfmt, the build linted by clippy -D warnings, cargo tests,
# rclpy integration tests.
# Every process that opens DDS runs inside scripts/netns (loopback only).
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

# The Python side (venv, wheels, interface package) does not feed the Rust
# build: it runs in the background beside it, and the rclpy tests wait for it.
step "Python venv, ROS 2 wheels, multirotor_msgs interface package (in the background)"
mkdir -p target
SETUP_LOG=target/setup_python.log
scripts/setup_python.sh >"$SETUP_LOG" 2>&1 &
SETUP_PID=$!
trap 'kill "$SETUP_PID" 2>/dev/null || true' EXIT

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo build of every target, linted (clippy -D warnings), and of the node binaries the rclpy tests start"
# One build: the dev-dependencies turn on no feature the binaries lack
# (ros_common/Cargo.toml, "Feature pins"; scripts/featdiff.py checks), so the
# dependencies the tests' build compiles are the ones the plain build and
# colcon's below find ready. featdiff reads `cargo tree --offline`, so the
# dependencies are fetched first (a fresh machine's registry is empty).
cargo fetch --locked
if ! python3 scripts/featdiff.py; then
    echo "the test build turns on features the plain build lacks (above): pin them in ros_common/Cargo.toml" >&2
    exit 1
fi
# Linted in the build itself: `cargo clippy` is `cargo check` with clippy-driver
# as the compiler of the workspace's own crates (RUSTC_WORKSPACE_WRAPPER, the
# lint levels in CLIPPY_ARGS), so a separate clippy step checks every
# dependency once more, in check mode (3.5-4.5 of CI's minutes on 2 cores).
# Here clippy-driver compiles our crates in the tests' build: the same lints on
# the same targets as `cargo clippy --workspace --all-targets -- -D warnings`
# (lib, bins, tests, examples, benches), each dependency built once. cargo
# keeps our crates built this way apart from the plain build's (their own
# metadata hash): a plain `cargo build --bins` after it would compile our
# libraries and binaries once more (70 s of a CI run). So the bins below are
# built with the same wrapper (the four packages without integration tests
# link their binaries, seconds), and colcon's build runs with it in its
# environment too, as a user's colcon inherits the user's: it finds
# everything ready. clippy-driver is rustc with lints added; the code it
# generates is rustc's. Doc tests are compiled when they run, below.
CLIPPY_DRIVER="$(rustc --print sysroot)/bin/clippy-driver"
[ -x "$CLIPPY_DRIVER" ] || CLIPPY_DRIVER="$(command -v clippy-driver)"
lint=(env "RUSTC_WORKSPACE_WRAPPER=$CLIPPY_DRIVER" "CLIPPY_ARGS=-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__")
TEST_TARGETS=(--lib --bins --tests)
"${lint[@]}" cargo test --workspace --locked --no-run --all-targets

step "cargo test (inside the private network namespace)"
"${lint[@]}" scripts/netns cargo test --workspace --offline "${TEST_TARGETS[@]}"
"${lint[@]}" scripts/netns cargo test --workspace --offline --doc

step "cargo build --workspace --bins (linted as above; what colcon's build below finds ready)"
"${lint[@]}" cargo build --workspace --locked --bins

step "Python set-up (started at the beginning)"
if ! wait "$SETUP_PID"; then
    cat "$SETUP_LOG"
    echo "scripts/setup_python.sh failed" >&2
    exit 1
fi
trap - EXIT
cat "$SETUP_LOG"

# --- colcon (issue 14): needs the cargo build and the venv above ---
step "colcon workspace: the README's plain colcon build (one cargo build, fresh after the one above), ament index, rclpy, DDS smoke test"
"${lint[@]}" scripts/colcon_check.sh
# --- end colcon ---

step "rclpy integration tests (pytest, inside the private network namespace)"
MULTIROTOR_BIN_DIR="$PWD/target/debug" scripts/run_pytests.sh --durations=25
