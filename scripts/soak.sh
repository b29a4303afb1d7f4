#!/usr/bin/env bash
# Soak test: SECONDS (default 600) of the 1 kHz loop in real time with
# recording on, inside the private network namespace (scripts/netns).
#
#   scripts/soak.sh [SECONDS]
#
# Starts `bag record --stats` (every system topic), then `multirotor_launch
# --realtime` (plant_node at 1 kHz, allocator_node, stabilizer_node; motor 1
# of the hexa fails at a third of the run), samples every second the resident
# memory (VmRSS, /proc/PID/status) and the open file descriptors
# (/proc/PID/fd) of the three nodes, the launcher and the recorder, stops the
# recorder when the launcher is done, and judges:
#
# - lost messages: the recorder counts DDS sequence-number gaps per writer on
#   every topic (all of them reliable); lost = the sum of the gaps, must be 0.
#   Messages a writer sent before the recorder matched it are reported
#   (before_match) but are not lost: volatile QoS does not deliver them.
# - resident memory flat: per process, end - start <= SOAK_RSS_GROWTH_KB
#   (default 8192 KiB), where start is the sample at the end of the warm-up
#   (SOAK_WARMUP seconds, default a tenth of the run, 5..60 s) and end the last
#   sample; peak is reported.
# - no growth in open files: per process, fds at the end <= fds at the start.
# - every process ran to the end (a node that died is a failure; the vehicle
#   holding or not is reported, not judged), and /state was recorded at
#   SOAK_MIN_STATE_RATE Hz at least (default 500). The plant advances one
#   1 ms control period per timer tick and, when a tick comes late, catches
#   up several periods and publishes one state for them, so on a loaded
#   machine fewer than 1000 states a second are published without any being
#   lost; the summary gives the published rate and the simulated time.
#
# Prints a table and, as the last line, the summary as JSON (also written to
# OUT/soak.json). Exit code 0 when every check passes, 1 otherwise.
#
# Environment: SOAK_BIN_DIR (default target/release; the binaries plant_node,
# allocator_node, stabilizer_node, multirotor_launch, bag), SOAK_OUT (output
# folder, default a new /tmp/soak.XXXXXX: bag, logs, samples.csv, soak.json),
# SOAK_WARMUP, SOAK_RSS_GROWTH_KB, SOAK_MIN_STATE_RATE, ROS_DOMAIN_ID.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
DURATION=${1:-600}
case "$DURATION" in
    ''|*[!0-9]*) echo "soak: SECONDS must be a whole number, got '$DURATION'" >&2; exit 2 ;;
esac
if [ "$DURATION" -lt 10 ]; then
    echo "soak: SECONDS must be at least 10" >&2
    exit 2
fi

if [ "${MULTIROTOR_NETNS:-}" != "1" ]; then
    exec "$ROOT/scripts/netns" "$0" "$@"
fi

BIN=${SOAK_BIN_DIR:-$ROOT/target/release}
for b in plant_node allocator_node stabilizer_node multirotor_launch bag; do
    if [ ! -x "$BIN/$b" ]; then
        echo "soak: $BIN/$b is missing; build it: cargo build --release -p plant_node -p allocator_node -p stabilizer_node -p multirotor_launch -p multirotor_bag (or set SOAK_BIN_DIR)" >&2
        exit 2
    fi
done
OUT=${SOAK_OUT:-$(mktemp -d /tmp/soak.XXXXXX)}
mkdir -p "$OUT"
WARMUP=${SOAK_WARMUP:-$(( DURATION / 10 < 5 ? 5 : (DURATION / 10 > 60 ? 60 : DURATION / 10) ))}
RSS_GROWTH_KB=${SOAK_RSS_GROWTH_KB:-8192}
MIN_STATE_RATE=${SOAK_MIN_STATE_RATE:-500}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-57}
FAIL_AT=$(( DURATION / 3 ))

pids=()
cleanup() {
    for p in "${pids[@]}"; do
        kill -INT "$p" 2>/dev/null || true
    done
}
trap cleanup EXIT

echo "soak: ${DURATION} s at 1 kHz in real time, recording; output in $OUT" >&2
rm -f "$OUT/soak.mcap" "$OUT/record_stats.json"
"$BIN/bag" record -o "$OUT/soak.mcap" --stats "$OUT/record_stats.json" >"$OUT/bag.log" 2>&1 &
BAG=$!
pids+=("$BAG")
# the recorder subscribes to the system topics up front; give it a moment
for _ in $(seq 50); do
    grep -q "bag record: writing" "$OUT/bag.log" 2>/dev/null && break
    sleep 0.1
done

"$BIN/multirotor_launch" --realtime --duration "$DURATION" --fail-at "$FAIL_AT" \
    --log-dir "$OUT/logs" --json >"$OUT/launch.json" 2>"$OUT/launch.log" &
LAUNCH=$!
pids+=("$LAUNCH")

# the launcher's children
child() { pgrep -P "$LAUNCH" -x "$1" | head -n1; }
declare -A PID=([bag]=$BAG [multirotor_launch]=$LAUNCH)
for _ in $(seq 100); do
    for n in plant_node allocator_node stabilizer_node; do
        [ -n "${PID[$n]:-}" ] || PID[$n]=$(child "$n" || true)
    done
    [ -n "${PID[plant_node]:-}" ] && [ -n "${PID[allocator_node]:-}" ] && [ -n "${PID[stabilizer_node]:-}" ] && break
    sleep 0.1
done

sample() {
    local t=$1 n p rss fds
    for n in plant_node allocator_node stabilizer_node multirotor_launch bag; do
        p=${PID[$n]:-}
        [ -n "$p" ] && [ -r "/proc/$p/status" ] || continue
        rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$p/status" 2>/dev/null || true)
        # the process may exit between the check above and here (set -e
        # with pipefail would end the script without a word)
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
# the recorder drains what is queued, then stops
sleep 0.5
kill -INT "$BAG" 2>/dev/null || true
bag_status=0
wait "$BAG" || bag_status=$?
trap - EXIT

python3 - "$OUT" "$DURATION" "$WARMUP" "$RSS_GROWTH_KB" "$launch_status" "$bag_status" "$MIN_STATE_RATE" <<'EOF'
import csv, json, os, re, sys

out, duration, warmup, growth_kb, launch_status, bag_status, min_rate = sys.argv[1:8]
duration, warmup, growth_kb, min_rate = int(duration), float(warmup), int(growth_kb), float(min_rate)
launch_status, bag_status = int(launch_status), int(bag_status)
problems = []

samples = {}
with open(os.path.join(out, "samples.csv")) as f:
    for row in csv.DictReader(f):
        samples.setdefault(row["process"], []).append(
            (float(row["t"]), int(row["rss_kb"]), int(row["fds"])))

last_t = max((s[-1][0] for s in samples.values()), default=0.0)
processes = {}
for name in ["plant_node", "allocator_node", "stabilizer_node", "multirotor_launch", "bag"]:
    s = samples.get(name, [])
    if not s:
        problems.append(f"{name}: no samples (did it start?)")
        continue
    after = [x for x in s if x[0] >= warmup] or s[-1:]
    first, start, end = s[0], after[0], s[-1]
    peak = max(x[1] for x in s)
    p = {
        "samples": len(s),
        "rss_kb": {"first": first[1], "start": start[1], "peak": peak, "end": end[1],
                   "growth": end[1] - start[1]},
        "fds": {"first": first[2], "start": start[2], "peak": max(x[2] for x in s), "end": end[2]},
        "last_sample_s": end[0],
    }
    processes[name] = p
    if end[0] < last_t - 3:
        problems.append(f"{name}: gone at {end[0]:.0f} s, before the end ({last_t:.0f} s)")
    if end[1] - start[1] > growth_kb:
        problems.append(f"{name}: resident memory grew {end[1] - start[1]} KiB after the warm-up (limit {growth_kb})")
    if end[2] > start[2]:
        problems.append(f"{name}: open files grew from {start[2]} to {end[2]}")

try:
    with open(os.path.join(out, "record_stats.json")) as f:
        rec = json.load(f)
except (OSError, ValueError) as e:
    rec = None
    problems.append(f"the recorder wrote no stats ({e}); see {out}/bag.log")
if rec is not None:
    if rec["lost"] != 0:
        lossy = {k: v["lost"] for k, v in rec["topics"].items() if v["lost"]}
        problems.append(f"{rec['lost']} messages lost (sequence gaps): {lossy}")
    if rec["received"] != rec["written"]:
        problems.append(f"the recorder received {rec['received']} but wrote {rec['written']}")
# simulated time the plant reached (its last log line)
plant_t = None
try:
    with open(os.path.join(out, "logs", "plant_node.log")) as f:
        m = re.findall(r"stopping at t = ([0-9.]+) s", f.read())
        plant_t = float(m[-1]) if m else None
except OSError:
    pass
state_rate = None
if rec is not None:
    states = rec["topics"].get("/state", {}).get("received", 0)
    span = plant_t or duration
    state_rate = states / span if span else 0.0
    if state_rate < min_rate:
        problems.append(f"/state recorded at {state_rate:.0f} Hz, below {min_rate:.0f} Hz")

launch = None
try:
    with open(os.path.join(out, "launch.json")) as f:
        launch = json.loads(f.read().strip().splitlines()[-1])
except (OSError, ValueError, IndexError):
    pass
if launch_status not in (0, 3):
    problems.append(f"multirotor_launch failed (exit {launch_status}); see {out}/launch.log")
if bag_status != 0:
    problems.append(f"bag record failed (exit {bag_status}); see {out}/bag.log")

summary = {
    "seconds": duration,
    "warmup_s": warmup,
    "rss_growth_limit_kb": growth_kb,
    "passed": not problems,
    "problems": problems,
    "lost": None if rec is None else rec["lost"],
    "plant_simulated_s": plant_t,
    "state_rate_hz": state_rate,
    "recorder": rec,
    "processes": processes,
    "launch": None if launch is None else {
        k: launch.get(k) for k in ("held", "states", "wall_seconds", "fault_type",
                                   "max_tilt_after_fault", "max_altitude_error", "error")},
    "output": out,
}
with open(os.path.join(out, "soak.json"), "w") as f:
    json.dump(summary, f, indent=1)

print(f"soak: {duration} s, warm-up {warmup:.0f} s, output {out}")
print(f"  {'process':18} {'RSS KiB first':>13} {'start':>8} {'peak':>8} {'end':>8} {'growth':>7}   fds first/start/peak/end")
for name, p in processes.items():
    r, d = p["rss_kb"], p["fds"]
    print(f"  {name:18} {r['first']:>13} {r['start']:>8} {r['peak']:>8} {r['end']:>8} {r['growth']:>7}   "
          f"{d['first']}/{d['start']}/{d['peak']}/{d['end']}")
if rec is not None:
    print(f"  recorder: received {rec['received']}, written {rec['written']}, lost (sequence gaps) {rec['lost']}, "
          f"duplicates {rec['duplicates']}, sent before it matched {rec['before_match']}")
    print(f"  /state published at {state_rate:.0f} Hz over {plant_t} s simulated (one state per timer tick)")
    for name, t in sorted(rec["topics"].items()):
        print(f"    {name:22} received {t['received']:>8}  lost {t['lost']}  before match {t['before_match']}")
if launch is not None:
    print(f"  launch: held {launch.get('held')}, {launch.get('states')} states, fault type {launch.get('fault_type')}, "
          f"wall {launch.get('wall_seconds', 0):.1f} s")
print("  " + ("PASSED" if not problems else "FAILED: " + "; ".join(problems)))
print(json.dumps(summary))
sys.exit(0 if not problems else 1)
EOF
