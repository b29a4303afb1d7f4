#!/usr/bin/env bash
# The RK4 step end to end, against numpy in the same run (docs/benchmarks.md,
# "The step"): steps/s of `plant_node simulate --frame hexa --failed 1
# --stabilize --poles=-20,-10 --step 0.0001` as the difference of a 20.2 s
# and a 0.2 s run (200,000 steps; start-up and design cancel), best of
# --repeat N (default 3), in
#   thesis:        the thesis's plant and control law: --no-drag
#                  --motor-time-constant 0 --no-position-hold --no-integral
#                  --no-recovery (every addition beyond the thesis off)
#   thesis plant:  --no-drag --motor-time-constant 0 only (the controller's
#                  additions on: position hold, the observer, recovery)
#   physical:      the default (drag, 30 ms motor lag, position hold, the observer)
#   vehicle:       physical, with the hexa written out as a vehicle file (the
#                  general-vehicle path: derived matrices, the general method)
# and the numpy RK4 of the same equations (model/benches/numpy_rk4.py).
#
#   scripts/bench_step.sh [--repeat N] [--against REV]
#
# --against REV also builds REV's plant_node (a git revision; release, in a
# throw-away worktree, its own target directory under target/bench_against/,
# kept for the next run) and measures its thesis-plant command in the same
# run: the code before a change against the code after it, on one machine.
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=3
against=""
while [ $# -gt 0 ]; do
  case $1 in
    --repeat) repeat=$2; shift 2 ;;
    --against) against=$2; shift 2 ;;
    *) echo "usage: scripts/bench_step.sh [--repeat N] [--against REV]" >&2; exit 2 ;;
  esac
done
scripts/setup_python.sh >/dev/null
cargo build --release -q -p plant_node
bin=target/release/plant_node
old_bin=""
if [ -n "$against" ]; then
  rev=$(git rev-parse --short "$against^{commit}")
  wt=$(mktemp -d "${TMPDIR:-/tmp}/bench_against.XXXXXX")
  git worktree add -q --detach "$wt" "$rev"
  CARGO_TARGET_DIR="$PWD/target/bench_against/$rev" cargo build --release -q -p plant_node --manifest-path "$wt/Cargo.toml"
  git worktree remove --force "$wt"
  old_bin=target/bench_against/$rev/release/plant_node
fi
vehicle=$(mktemp --suffix=.yaml)
trap 'rm -f "$vehicle"' EXIT
$bin vehicle show hexa > "$vehicle"
numpy=$(.venv/bin/python model/benches/numpy_rk4.py | .venv/bin/python -c 'import json,sys; print(json.load(sys.stdin)["numpy_rk4_steps_per_s"])')
run() { # seconds of one run
  local b=$1 s e; shift
  s=$(date +%s.%N); "$b" simulate "$@" >/dev/null; e=$(date +%s.%N)
  echo "$e - $s" | bc -l
}
rate() { # best steps/s over the repeats: rate BIN ARGS...
  local b=$1 best=0 long short r; shift
  for _ in $(seq "$repeat"); do
    long=$(run "$b" --duration 20.2 "$@"); short=$(run "$b" --duration 0.2 "$@")
    r=$(echo "200000 / ($long - $short)" | bc -l)
    best=$(echo "if ($r > $best) $r else $best" | bc -l)
  done
  printf '%.0f' "$best"
}
common=(--failed 1 --stabilize --poles=-20,-10 --step 0.0001 --json)
plain=(--no-drag --motor-time-constant 0)
thesis=$(rate $bin --frame hexa "${common[@]}" "${plain[@]}" --no-position-hold --no-integral --no-recovery)
thesis_plant=$(rate $bin --frame hexa "${common[@]}" "${plain[@]}")
physical=$(rate $bin --frame hexa "${common[@]}")
general=$(rate $bin --vehicle "$vehicle" "${common[@]}")
old=0
[ -n "$old_bin" ] && old=$(rate "$old_bin" --frame hexa "${common[@]}" "${plain[@]}")
load=$(cut -d' ' -f1-3 /proc/loadavg)
python3 - "$numpy" "$thesis" "$thesis_plant" "$physical" "$general" "$old" "${against:-}" "$load" <<'PY'
import sys
numpy, thesis, plant, physical, general, old = map(float, sys.argv[1:7])
against, load = sys.argv[7], sys.argv[8]
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
print(f"machine: {open('/proc/cpuinfo').read().count('processor')} cpus ({cpu}), load average {load}")
print(f"numpy RK4, same equations: {numpy:,.0f} steps/s")
print(f"thesis (plant and law):    {thesis:,.0f} steps/s = {thesis/numpy:,.0f}x numpy")
print(f"thesis plant, our control: {plant:,.0f} steps/s = {plant/numpy:,.0f}x numpy")
print(f"physical (drag, lag, position hold, observer): {physical:,.0f} steps/s = {physical/numpy:,.0f}x numpy")
print(f"general-vehicle path (physical): {general:,.0f} steps/s = {general/physical:.3f} of the built-in")
if old:
    print(f"{against} (thesis-plant command): {old:,.0f} steps/s = {old/numpy:,.0f}x numpy; "
          f"this tree's thesis {thesis/old:.2f}x, thesis plant {plant/old:.2f}x, physical {physical/old:.2f}x of it")
PY
