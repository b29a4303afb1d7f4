#!/usr/bin/env bash
# The main job: build the three nodes and the launcher (release), then fly the
# default scenario over DDS inside scripts/netns (hexa hovering, motor 1 fails
# at 0.5 s, stabilizer active, 3 s simulated, lockstep), record it into
# bags/main_job.mcap and print the summary.
#
#   scripts/main_job.sh [multirotor_launch OPTIONS...]
#       e.g. --realtime, --frame quad --failed 2, --duration 5, --json, --record bags/run.mcap
#
# Exit code: 0 if the vehicle held, 3 if not, 1 on an error.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
cargo build --release -q -p plant_node -p allocator_node -p stabilizer_node -p detector_node -p multirotor_launch -p multirotor_bag
# every run leaves a bag: bags/main_job.mcap unless --record says otherwise
record=()
case " $* " in
  *" --record "*|*" --record="*|*" --help "*|*" -h "*) ;;
  *) rm -f bags/main_job.mcap; record=(--record bags/main_job.mcap) ;;
esac
scripts/netns target/release/multirotor_launch "${record[@]}" "$@" && status=0 || status=$?
if [ ${#record[@]} -gt 0 ] && [ -f bags/main_job.mcap ]; then
  echo "bag: bags/main_job.mcap (replay: scripts/netns target/release/bag play bags/main_job.mcap; plots: target/release/bag plot bags/main_job.mcap -o bags/main_job_plots)"
fi
exit $status
