#!/usr/bin/env bash
# The main job: build the three nodes and the launcher (release), then fly the
# default scenario over DDS inside scripts/netns (hexa hovering, motor 1 fails
# at 0.5 s, stabilizer active, 3 s simulated, lockstep) and print the summary.
#
#   scripts/main_job.sh [multirotor_launch OPTIONS...]
#       e.g. --realtime, --frame quad --failed 2, --duration 5, --json, --record bags/run.mcap
#
# Exit code: 0 if the vehicle held, 3 if not, 1 on an error.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
cargo build --release -q -p plant_node -p allocator_node -p stabilizer_node -p multirotor_launch
exec scripts/netns target/release/multirotor_launch "$@"
