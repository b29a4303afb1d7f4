#!/usr/bin/env bash
# One-shot publisher benchmark (docs/transport.md): starts plant (realtime,
# hexa), allocator and stabilizer, then runs N fresh `ros2 topic pub --once`
# processes one after the other (tests/topic_pub.py: wait for one matching
# subscription, publish, keep alive 0.1 s, exit), alternating fault_set and
# flight_state, and prints how many the nodes applied and the latency
# distribution publish -> applied. Exit status 0 when every one was applied
# within 100 ms. Everything runs inside scripts/netns.
#
#   scripts/bench_oneshot.sh [-n 50] [--wait-fault-set 1] [--keep-alive 0.1] [--recorder] [--json] [--log-dir DIR]
#   scripts/bench_oneshot.sh -n 40 --freeze-publisher 0.03,0.4   # stall each publisher: what the nodes miss and say
#   scripts/bench_oneshot.sh --discovery 100 [--recorder]   # fresh participants, each timed until matched
#
# MULTIROTOR_BIN_DIR=target/debug uses those binaries instead of building
# the release ones.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${MULTIROTOR_BIN_DIR:-}" ]; then
    cargo build --release -q -p plant_node -p allocator_node -p stabilizer_node -p multirotor_bag
    MULTIROTOR_BIN_DIR=target/release
fi
scripts/setup_python.sh
# shellcheck disable=SC1091
. install/setup.sh
echo "bench_oneshot: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg), bins $MULTIROTOR_BIN_DIR" >&2
exec scripts/netns python tests/oneshot.py --bins "$MULTIROTOR_BIN_DIR" "$@"
