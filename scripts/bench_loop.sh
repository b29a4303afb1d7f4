#!/usr/bin/env bash
# The loop benchmark (docs/benchmarks.md): builds the three nodes, the
# recorder and loop_bench (release), then runs loop_bench inside scripts/netns:
# the lockstep loop with `bag record`, as three processes and as one process,
# reporting control steps/s, state→command latency (p50, p99, max), recorder
# messages/s and CPU per node, and the ratio one process / three processes.
#
#   scripts/bench_loop.sh [loop_bench OPTIONS...]
#       e.g. --repeat 3, --steps 50000, --no-record, --only one-process, --json
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p plant_node -p allocator_node -p stabilizer_node -p multirotor_bag -p loop_bench
exec scripts/netns target/release/loop_bench "$@"
