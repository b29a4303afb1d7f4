#!/usr/bin/env bash
# The detection soak with stalls: scripts/soak_detect.sh for SECONDS (default
# 20) while the nodes named in WHO (default stabilizer_node; a regex over the
# node names, e.g. 'plant_node|stabilizer_node') are stopped (SIGSTOP) for
# STALL_S seconds (default 0.15) STALLS times (default 6), one a second from
# 12 s on: what a loaded CI machine does to one process now and then. Judged
# as the soak is (docs/detection.md, "Stalls"); the judge's verdict and its
# problems on the last line.
#
#   SOAK_BIN_DIR=target/debug scripts/netns scripts/soak_detect_stall.sh [SECONDS]
#
# Must run inside scripts/netns (the soak opens DDS). SOAK_OUT as for the soak.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
SECONDS_RUN=${1:-20}
BIN=$(cd "${SOAK_BIN_DIR:-target/release}" && pwd)
OUT=${SOAK_OUT:-$(mktemp -d "${TMPDIR:-/tmp}/soak_detect_stall.XXXXXX")}
WHO=${WHO:-stabilizer_node}
STALL_S=${STALL_S:-0.15}
STALLS=${STALLS:-6}
mkdir -p "$OUT"
SOAK_BIN_DIR=$BIN SOAK_OUT=$OUT scripts/soak_detect.sh "$SECONDS_RUN" > "$OUT/soak.stdout" 2> "$OUT/soak.stderr" &
soak=$!
sleep 12
for _ in $(seq 1 "$STALLS"); do
    mapfile -t pids < <(pgrep -f "^$BIN/($WHO)( |$)" || true)
    if [ "${#pids[@]}" -gt 0 ]; then
        kill -STOP "${pids[@]}"
        sleep "$STALL_S"
        kill -CONT "${pids[@]}"
    fi
    sleep 0.85
done
rc=0
wait "$soak" || rc=$?
echo "soak_detect_stall: $STALLS stalls of $STALL_S s of ($WHO); plant watchdog fallbacks: $(grep -c 'falling back' "$OUT/logs/plant_node.log" || true); declarations logged: $(grep -c 'detected' "$OUT/logs/detector_node.log" || true); output in $OUT" >&2
tail -n 1 "$OUT/soak.stdout"
exit "$rc"
