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
#   scripts/main_job.sh --secure [OPTIONS...]
#       SROS2 (docs/security.md): makes a keystore in a temporary folder and
#       flies secured (Enforce), every process under its own enclave, the
#       recorder under /bag_record; the same summary as unsecured.
#
# MAIN_JOB_BIN_DIR=DIR uses the binaries in DIR and builds nothing (the tests
# run it with the debug build); by default the release build is made and used.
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

# --secure anywhere: taken out of the launcher's options
secure=
args=()
for a in "$@"; do
    if [ "$a" = "--secure" ]; then secure=1; else args+=("$a"); fi
done
set -- "${args[@]+"${args[@]}"}"

if [ -n "${MAIN_JOB_BIN_DIR:-}" ]; then
    BIN=$(cd "$MAIN_JOB_BIN_DIR" && pwd)
else
    cargo build --release -q -p plant_node -p allocator_node -p stabilizer_node -p detector_node -p multirotor_launch -p multirotor_bag -p multirotor_foxglove
    BIN=$ROOT/target/release
fi

if [ -n "$secure" ]; then
    keystore=$(mktemp -d "${TMPDIR:-/tmp}/multirotor_keystore.XXXXXX")
    trap 'rm -rf "$keystore"' EXIT
    "$BIN/multirotor_launch" security create-keystore "$keystore" >&2
    export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE=$keystore
    unset ROS_SECURITY_ENCLAVE_OVERRIDE
    echo "main_job.sh: secured (SROS2, Enforce), keystore $keystore (removed at the end)" >&2
fi

if [ -n "$foxglove" ]; then
    # The nodes and the bridge inside scripts/netns; the bridge also listens on a
    # Unix socket in the filesystem, which the relay (outside, no DDS) serves on
    # 127.0.0.1:PORT of this machine.
    sock=$ROOT/target/foxglove_$$.sock
    relay_pid=
    cleanup() {
        [ -n "$relay_pid" ] && kill "$relay_pid" 2>/dev/null || true
        rm -f "$sock"
        [ -n "$secure" ] && rm -rf "$keystore"
    }
    trap cleanup EXIT
    python3 scripts/foxglove_relay.py --listen "127.0.0.1:$foxglove" --unix "$sock" &
    relay_pid=$!
    echo "Foxglove/Lichtblick: open a connection to ws://localhost:$foxglove (Foxglove WebSocket), import bags/foxglove_live.json; Ctrl-C ends the flight"
    # the launcher takes Ctrl-C (the whole foreground group gets it) and ends normally
    status=0
    scripts/netns "$BIN/multirotor_launch" --realtime --duration 1e9 \
        --foxglove "$foxglove" --foxglove-socket "$sock" "$@" || status=$?
    exit $status
fi

# every run leaves a bag: bags/main_job.mcap unless --record says otherwise
record=()
case " $* " in
  *" --record "*|*" --record="*|*" --help "*|*" -h "*) ;;
  *) rm -f bags/main_job.mcap; record=(--record bags/main_job.mcap) ;;
esac
scripts/netns "$BIN/multirotor_launch" "${record[@]+"${record[@]}"}" "$@" && status=0 || status=$?
if [ ${#record[@]} -gt 0 ] && [ -f bags/main_job.mcap ]; then
  echo "bag: bags/main_job.mcap (replay: scripts/netns target/release/bag play bags/main_job.mcap; plots: target/release/bag plot bags/main_job.mcap -o bags/main_job_plots)"
fi
exit $status
