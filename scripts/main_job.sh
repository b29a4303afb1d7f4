#!/usr/bin/env bash
# The main job: build the three nodes and the launcher (release), then fly the
# default scenario over DDS inside scripts/netns (hexa hovering, motor 1 fails
# at 0.5 s, stabilizer active, 3 s simulated, lockstep), record it into
# bags/main_job.mcap and print the summary.
#
#   scripts/main_job.sh [multirotor_launch OPTIONS...]
#       e.g. --realtime, --frame quad --failed 2, --duration 5, --json, --record bags/run.mcap
#   scripts/main_job.sh --foxglove [PORT] [OPTIONS...]
#       live: flies in real time until Ctrl-C with the Foxglove bridge, reachable
#       from this machine at ws://127.0.0.1:PORT (8765) through a relay outside
#       the namespace (docs/foxglove.md); no bag unless --record is given.
#
# Exit code: 0 if the vehicle held, 3 if not, 1 on an error.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"

# --foxglove [PORT] first: the live mode
foxglove=
if [ "${1:-}" = "--foxglove" ]; then
    shift
    foxglove=8765
    if [[ "${1:-}" =~ ^[0-9]+$ ]]; then foxglove=$1; shift; fi
fi
case " $* " in
  *" --foxglove "*|*" --foxglove="*)
    echo "main_job.sh: put --foxglove [PORT] first" >&2; exit 2 ;;
esac

cargo build --release -q -p plant_node -p allocator_node -p stabilizer_node -p detector_node -p multirotor_launch -p multirotor_bag -p multirotor_foxglove

if [ -n "$foxglove" ]; then
    # The nodes and the bridge inside scripts/netns; the bridge also listens on a
    # Unix socket in the filesystem, which the relay (outside, no DDS) serves on
    # 127.0.0.1:PORT of this machine.
    sock=$ROOT/target/foxglove_$$.sock
    relay_pid=
    cleanup() {
        [ -n "$relay_pid" ] && kill "$relay_pid" 2>/dev/null || true
        rm -f "$sock"
    }
    trap cleanup EXIT
    python3 scripts/foxglove_relay.py --listen "127.0.0.1:$foxglove" --unix "$sock" &
    relay_pid=$!
    echo "Foxglove/Lichtblick: open a connection to ws://localhost:$foxglove (Foxglove WebSocket), import bags/foxglove_live.json; Ctrl-C ends the flight"
    # the launcher takes Ctrl-C (the whole foreground group gets it) and ends normally
    status=0
    scripts/netns target/release/multirotor_launch --realtime --duration 1e9 \
        --foxglove "$foxglove" --foxglove-socket "$sock" "$@" || status=$?
    exit $status
fi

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
