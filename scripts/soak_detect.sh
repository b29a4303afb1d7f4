#!/usr/bin/env bash
# Detection soak: SECONDS (default 600) of a noisy 1 kHz realtime hexa hover
# with detection on, torque pulses on `disturbance` and a pitch manoeuvre,
# inside the private network namespace (scripts/netns); no motor fails.
#
#   scripts/soak_detect.sh [SECONDS]
#
# Starts `bag record --stats` (the loop's topics, the detector's, state_truth
# and imu), then `multirotor_launch --realtime --detect` (plant_node with
# sensor_noise, allocator_node and stabilizer_node on detected_fault_set,
# detector_node; the launcher's fault is due after the end, so none strikes)
# and `scripts/soak_detect.py drive` (rclpy): 0.3 N m torque pulses of 20 ms
# about body E1, E2, E3 in turn, alternating sign, every second, and
# flight_state theta 0.1 rad for 3 s from a third of the run, after which
# position hold flies the vehicle back to where it started
# (docs/detection.md, "Realtime soak"). Samples every second which processes
# are alive (and their VmRSS, open files), stops the recorder and the driver
# when the launcher is done, then `scripts/soak_detect.py judge` checks:
#
# - zero declarations: no detected_fault_set with a motor, no detector/status
#   with a detected motor or an event, nothing in the detector's log or the
#   launcher's summary;
# - the vehicle held on the true state: tilt < 0.5 rad (the fly-back after the pitch manoeuvre tilts up to the position loop's limit, at most 0.45); once settled (15 s
#   after a flight_state change) |phi|, |theta - commanded| < 0.05 rad;
#   |z - z0| < 0.2 m; back within 0.5 m of the start at the end
#   (SOAK_TILT_LIMIT, SOAK_ATTITUDE_LIMIT, SOAK_ALTITUDE_LIMIT);
# - every process alive to the end;
# - every pulse applied: the plant logged it and its end (exactly 20 ms later);
#   and felt: the true body rate about its axis moved by at least a quarter of
#   the open-loop tau * dt / I in its direction for three quarters of the
#   pulses, and by half of it on average.
#
# It reports the detector's margin: the largest residual norm on
# detector/status against the threshold (the driver sets the detector's
# status_period to 1 ms, so nearly every sample's residual is published).
#
# Prints a table and, as the last line, the summary as JSON (also written to
# OUT/soak_detect.json). Exit code 0 when every check passes, 1 otherwise.
#
# Environment: SOAK_BIN_DIR (default target/release; plant_node,
# allocator_node, stabilizer_node, detector_node, multirotor_launch, bag),
# SOAK_OUT (default a new /tmp/soak_detect.XXXXXX), SOAK_ATTITUDE_LIMIT,
# SOAK_ALTITUDE_LIMIT, SOAK_STATUS_PERIOD, ROS_DOMAIN_ID. Needs the venv of
# scripts/setup_python.sh (rclpy, mcap).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
DURATION=${1:-600}
case "$DURATION" in
    ''|*[!0-9]*) echo "soak_detect: SECONDS must be a whole number, got '$DURATION'" >&2; exit 2 ;;
esac
if [ "$DURATION" -lt 10 ]; then
    echo "soak_detect: SECONDS must be at least 10" >&2
    exit 2
fi

if [ "${MULTIROTOR_NETNS:-}" != "1" ]; then
    exec "$ROOT/scripts/netns" "$0" "$@"
fi

BIN=${SOAK_BIN_DIR:-$ROOT/target/release}
for b in plant_node allocator_node stabilizer_node detector_node multirotor_launch bag; do
    if [ ! -x "$BIN/$b" ]; then
        echo "soak_detect: $BIN/$b is missing; build it: cargo build --workspace --release --bins (or set SOAK_BIN_DIR)" >&2
        exit 2
    fi
done
if [ ! -f "$ROOT/install/setup.sh" ]; then
    echo "soak_detect: no install/setup.sh; run scripts/setup_python.sh" >&2
    exit 2
fi
# shellcheck disable=SC1091
. "$ROOT/install/setup.sh"
OUT=${SOAK_OUT:-$(mktemp -d /tmp/soak_detect.XXXXXX)}
mkdir -p "$OUT"
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-58}
FAIL_AT=$(( DURATION + 3600 ))
read -r l1 l5 l15 _ </proc/loadavg
echo "{\"1min\": $l1, \"5min\": $l5, \"15min\": $l15}" >"$OUT/load.json"

pids=()
cleanup() {
    for p in "${pids[@]}"; do
        kill -INT "$p" 2>/dev/null || true
    done
}
trap cleanup EXIT

echo "soak_detect: ${DURATION} s realtime with detection, pulses and a pitch manoeuvre; load $l1 $l5 $l15; output in $OUT" >&2
rm -f "$OUT/soak.mcap" "$OUT/record_stats.json"
"$BIN/bag" record -o "$OUT/soak.mcap" --stats "$OUT/record_stats.json" --topics \
    /state /state_truth /imu /motor_command /allocation /fault_set /flight_state \
    /stabilizer/status /disturbance /detector/status /detected_fault_set \
    >"$OUT/bag.log" 2>&1 &
BAG=$!
pids+=("$BAG")
for _ in $(seq 50); do
    grep -q "bag record: writing" "$OUT/bag.log" 2>/dev/null && break
    sleep 0.1
done

"$BIN/multirotor_launch" --realtime --detect --duration "$DURATION" --fail-at "$FAIL_AT" \
    --log-dir "$OUT/logs" --json >"$OUT/launch.json" 2>"$OUT/launch.log" &
LAUNCH=$!
pids+=("$LAUNCH")
python "$ROOT/scripts/soak_detect.py" drive "$OUT" "$DURATION" >"$OUT/driver.log" 2>&1 &
DRIVER=$!
pids+=("$DRIVER")

child() { pgrep -P "$LAUNCH" -x "$1" | head -n1; }
declare -A PID=([bag]=$BAG [multirotor_launch]=$LAUNCH [driver]=$DRIVER)
NODES="plant_node allocator_node stabilizer_node detector_node"
for _ in $(seq 100); do
    missing=0
    for n in $NODES; do
        [ -n "${PID[$n]:-}" ] || PID[$n]=$(child "$n" || true)
        [ -n "${PID[$n]:-}" ] || missing=1
    done
    [ "$missing" = 0 ] && break
    sleep 0.1
done

sample() {
    local t=$1 n p rss fds
    for n in $NODES multirotor_launch bag driver; do
        p=${PID[$n]:-}
        [ -n "$p" ] && [ -r "/proc/$p/status" ] || continue
        rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$p/status" 2>/dev/null || true)
        fds=$(find "/proc/$p/fd" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l || true)
        [ -n "$rss" ] && echo "$t,$n,$p,$rss,$fds"
    done
    return 0
}

echo "t,process,pid,rss_kb,fds" >"$OUT/samples.csv"
start=$(date +%s.%N)
while kill -0 "$LAUNCH" 2>/dev/null; do
    now=$(date +%s.%N)
    sample "$(awk -v a="$now" -v b="$start" 'BEGIN {printf "%.1f", a - b}')" >>"$OUT/samples.csv"
    sleep 1
done
launch_status=0
wait "$LAUNCH" || launch_status=$?
sleep 0.5
kill -INT "$DRIVER" "$BAG" 2>/dev/null || true
driver_status=0
wait "$DRIVER" || driver_status=$?
bag_status=0
wait "$BAG" || bag_status=$?
trap - EXIT
echo "{\"multirotor_launch\": $launch_status, \"driver\": $driver_status, \"bag\": $bag_status}" >"$OUT/statuses.json"

exec python "$ROOT/scripts/soak_detect.py" judge "$OUT" "$DURATION"
