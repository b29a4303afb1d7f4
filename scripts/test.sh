#!/usr/bin/env bash
# The project's test command (README, second command; .ci/run calls it).
# On a fresh machine it installs what it needs: the Python venv with the ROS 2
# Kilted wheels and pip's cmake, the multirotor_msgs interface package, the Rust
# build. Then: rustfmt, clippy -D warnings, cargo tests, rclpy integration tests.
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

step "cargo clippy --all-targets -D warnings"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo build (tests and the node binaries the rclpy tests start)"
# One build: the dev-dependencies turn on no feature the binaries lack
# (ros_common/Cargo.toml, "Feature pins"; scripts/featdiff.py checks), so the
# plain `cargo build --bins` after the tests' build compiles nothing, and
# neither does colcon's below.
if ! python3 scripts/featdiff.py; then
    echo "the test build turns on features the plain build lacks (above): pin them in ros_common/Cargo.toml" >&2
    exit 1
fi
# The examples (table and figure generators, docs/) are not built here: clippy
# --all-targets above has checked them, and no test runs one: building and
# linking their 13 binaries would be CI time for nothing. Doc tests are
# compiled when they run, below.
TEST_TARGETS=(--lib --bins --tests)
cargo test --workspace --locked --no-run "${TEST_TARGETS[@]}"
cargo build --workspace --locked --bins

step "cargo test (inside the private network namespace)"
scripts/netns cargo test --workspace --offline "${TEST_TARGETS[@]}"
scripts/netns cargo test --workspace --offline --doc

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
scripts/colcon_check.sh
# --- end colcon ---

step "rclpy integration tests (pytest, inside the private network namespace)"
MULTIROTOR_BIN_DIR="$PWD/target/debug" scripts/run_pytests.sh --durations=25
