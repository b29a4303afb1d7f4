#!/usr/bin/env bash
# The project's test command (README, second command; .ci/run calls it).
# On a fresh machine it installs what it needs: the Python venv with the ROS 2
# Kilted wheels and pip's cmake, the multirotor_msgs interface package, the Rust
# build. Then: rustfmt, clippy -D warnings, cargo tests, rclpy integration tests.
# Every process that opens DDS runs inside scripts/netns (loopback only).
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "Python venv, ROS 2 wheels, multirotor_msgs interface package"
scripts/setup_python.sh

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy --all-targets -D warnings"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo build (tests and the node binaries the rclpy tests start)"
cargo test --workspace --locked --no-run
cargo build --workspace --locked --bins

step "cargo test (inside the private network namespace)"
scripts/netns cargo test --workspace --offline

step "rclpy integration tests (pytest, inside the private network namespace)"
MULTIROTOR_BIN_DIR="$PWD/target/debug" scripts/run_pytests.sh
