#!/usr/bin/env bash
# The RK4 step end to end, against numpy in the same run (docs/benchmarks.md,
# "The step"): steps/s of `plant_node simulate --frame hexa --failed 1
# --stabilize --poles=-20,-10 --step 0.0001` as the difference of a 20.2 s
# and a 0.2 s run (200,000 steps; start-up and design cancel), best of
# --repeat N (default 3), in
#   thesis:   --no-drag --motor-time-constant 0 (the thesis's equations)
#   physical: the default (drag, 30 ms motor lag, position hold, the observer)
#   vehicle:  physical, with the hexa written out as a vehicle file (the
#             general-vehicle path: derived matrices, the general method)
# and the numpy RK4 of the same equations (model/benches/numpy_rk4.py).
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=3
[ "${1:-}" = "--repeat" ] && repeat=$2
scripts/setup_python.sh >/dev/null
cargo build --release -q -p plant_node
bin=target/release/plant_node
vehicle=$(mktemp --suffix=.yaml)
trap 'rm -f "$vehicle"' EXIT
$bin vehicle show hexa > "$vehicle"
numpy=$(.venv/bin/python model/benches/numpy_rk4.py | .venv/bin/python -c 'import json,sys; print(json.load(sys.stdin)["numpy_rk4_steps_per_s"])')
run() { # seconds of one run
  local s e
  s=$(date +%s.%N); "$bin" simulate "$@" >/dev/null; e=$(date +%s.%N)
  echo "$e - $s" | bc -l
}
rate() { # best steps/s over the repeats
  local best=0 long short r
  for _ in $(seq "$repeat"); do
    long=$(run --duration 20.2 "$@"); short=$(run --duration 0.2 "$@")
    r=$(echo "200000 / ($long - $short)" | bc -l)
    best=$(echo "if ($r > $best) $r else $best" | bc -l)
  done
  printf '%.0f' "$best"
}
common=(--failed 1 --stabilize --poles=-20,-10 --step 0.0001 --json)
thesis=$(rate --frame hexa "${common[@]}" --no-drag --motor-time-constant 0)
physical=$(rate --frame hexa "${common[@]}")
general=$(rate --vehicle "$vehicle" "${common[@]}")
load=$(cut -d' ' -f1-3 /proc/loadavg)
python3 - "$numpy" "$thesis" "$physical" "$general" "$load" <<'PY'
import sys
numpy, thesis, physical, general = map(float, sys.argv[1:5])
print(f"machine: {open('/proc/cpuinfo').read().count('processor')} cpus, load average {sys.argv[5]}")
print(f"numpy RK4, same equations: {numpy:,.0f} steps/s")
print(f"thesis configuration:  {thesis:,.0f} steps/s = {thesis/numpy:,.0f}x numpy")
print(f"physical (drag, lag, position hold): {physical:,.0f} steps/s = {physical/numpy:,.0f}x numpy")
print(f"general-vehicle path (physical): {general:,.0f} steps/s = {general/physical:.3f} of the built-in")
PY
