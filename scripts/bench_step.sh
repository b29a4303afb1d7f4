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
#   scripts/bench_step.sh [--repeat N] [--against REV]... [--instructions]
#
# --against REV (repeatable) also builds REV's plant_node (a git revision;
# release, in a throw-away worktree, its own target directory under
# target/bench_against/, kept for the next run) and measures it in the same
# run, in every configuration it has flags for: the code before a change
# against the code after it, on one machine.
# --instructions also counts the instructions a step of each configuration
# (valgrind's callgrind, the difference of a 2.2 s and a 0.2 s run: 20,000
# steps), which do not depend on the machine's load.
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=3
against=()
instructions=0
while [ $# -gt 0 ]; do
  case $1 in
    --repeat) repeat=$2; shift 2 ;;
    --against) against+=("$2"); shift 2 ;;
    --instructions) instructions=1; shift ;;
    *) echo "usage: scripts/bench_step.sh [--repeat N] [--against REV]... [--instructions]" >&2; exit 2 ;;
  esac
done
if [ "$instructions" = 1 ] && ! command -v valgrind >/dev/null; then
  echo "--instructions needs valgrind" >&2; exit 2
fi
scripts/setup_python.sh >/dev/null
cargo build --release -q -p plant_node
bin=target/release/plant_node
old_revs=()
old_bins=()
for a in "${against[@]}"; do
  rev=$(git rev-parse --short "$a^{commit}")
  wt=$(mktemp -d "${TMPDIR:-/tmp}/bench_against.XXXXXX")
  git worktree add -q --detach "$wt" "$rev"
  CARGO_TARGET_DIR="$PWD/target/bench_against/$rev" cargo build --release -q -p plant_node --manifest-path "$wt/Cargo.toml"
  git worktree remove --force "$wt"
  old_revs+=("$rev")
  old_bins+=("target/bench_against/$rev/release/plant_node")
done
vehicle=$(mktemp --suffix=.yaml)
trap 'rm -f "$vehicle"' EXIT
$bin vehicle show hexa > "$vehicle"
numpy=0
run() { # seconds of one run
  local b=$1 s e; shift
  s=$(date +%s.%N); "$b" simulate "$@" >/dev/null; e=$(date +%s.%N)
  echo "$e - $s" | bc -l
}
ir() { # instructions a step: ir BIN ARGS...
  local b=$1 n long short; shift
  n() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 >/dev/null | awk '/Collected/ {print $4}'; }
  long=$(n "$b" simulate --duration 2.2 "$@"); short=$(n "$b" simulate --duration 0.2 "$@")
  echo $(( (long - short) / 20000 ))
}
common=(--failed 1 --stabilize --poles=-20,-10 --step 0.0001 --json)
plain=(--no-drag --motor-time-constant 0)
additions_off=(--no-position-hold --no-integral --no-recovery)
supports() { # does BIN take every flag of FLAGS...: supports BIN FLAGS...
  local b=$1 help f; shift
  help=$("$b" simulate --help)
  for f in "$@"; do case $f in --*) grep -q -- "${f%%=*}" <<<"$help" || return 1 ;; esac; done
}
# the runs: "label config" and its flags; every repeat runs them all in turn
# (interleaved, so that a change of the machine's speed meets them alike)
declare -A flags_of best_of
order=()
add_runs() { # add_runs BIN LABEL
  local b=$1 label=$2 name f
  for name in thesis thesis_plant physical vehicle; do
    case $name in
      thesis) f=(--frame hexa "${common[@]}" "${plain[@]}" "${additions_off[@]}") ;;
      thesis_plant) f=(--frame hexa "${common[@]}" "${plain[@]}") ;;
      physical) f=(--frame hexa "${common[@]}") ;;
      vehicle) [ "$label" = this ] || continue; f=(--vehicle "$vehicle" "${common[@]}") ;;
    esac
    supports "$b" "${f[@]}" || continue
    order+=("$label $name")
    flags_of["$label $name"]="$b ${f[*]}"
    best_of["$label $name"]=0
  done
}
add_runs "$bin" this
for k in "${!old_bins[@]}"; do add_runs "${old_bins[$k]}" "${old_revs[$k]}"; done
for _ in $(seq "$repeat"); do
  # numpy too, best of the repeats as the Rust runs
  r=$(.venv/bin/python model/benches/numpy_rk4.py | .venv/bin/python -c 'import json,sys; print(json.load(sys.stdin)["numpy_rk4_steps_per_s"])')
  numpy=$(echo "if ($r > $numpy) $r else $numpy" | bc -l)
  for key in "${order[@]}"; do
    read -r -a cmd <<<"${flags_of[$key]}"
    long=$(run "${cmd[@]:0:1}" --duration 20.2 "${cmd[@]:1}")
    short=$(run "${cmd[@]:0:1}" --duration 0.2 "${cmd[@]:1}")
    r=$(echo "200000 / ($long - $short)" | bc -l)
    best_of[$key]=$(echo "if ($r > ${best_of[$key]}) $r else ${best_of[$key]}" | bc -l)
  done
done
results=$(
  for key in "${order[@]}"; do
    read -r -a cmd <<<"${flags_of[$key]}"
    i=-
    [ "$instructions" = 1 ] && i=$(ir "${cmd[@]}")
    printf '%s %.0f %s\n' "$key" "${best_of[$key]}" "$i"
  done
  for k in "${!old_bins[@]}"; do
    supports "${old_bins[$k]}" --frame hexa "${common[@]}" "${plain[@]}" "${additions_off[@]}" || echo "${old_revs[$k]} thesis - -"
  done
)
load=$(cut -d' ' -f1-3 /proc/loadavg)
echo "$results" >&2
python3 - "$numpy" "$load" "$results" <<'PY'
import sys
numpy, load, results = float(sys.argv[1]), sys.argv[2], sys.argv[3]
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
rows = [l.split() for l in results.splitlines() if l.strip()]
runs = {}
for label, name, rate, ins in rows:
    runs.setdefault(label, {})[name] = (None if rate == "-" else float(rate), None if ins == "-" else int(ins))
names = {"thesis": "thesis (plant and law)", "thesis_plant": "thesis plant, our control",
         "physical": "physical (drag, lag, position hold, observer)", "vehicle": "general-vehicle path (physical)"}
print(f"machine: {open('/proc/cpuinfo').read().count('processor')} cpus ({cpu}), load average {load}")
print(f"numpy RK4, same equations: {numpy:,.0f} steps/s")
this = runs.pop("this")
for name, (rate, ins) in this.items():
    extra = f", {ins:,} instructions a step" if ins else ""
    if name == "vehicle":
        ratio = this["physical"][0]
        print(f"{names[name]}: {rate:,.0f} steps/s = {rate/ratio:.3f} of the built-in{extra}")
    else:
        print(f"{names[name]}: {rate:,.0f} steps/s = {rate/numpy:,.0f}x numpy{extra}")
for label, cfgs in runs.items():
    for name, (rate, ins) in cfgs.items():
        if rate is None:
            print(f"{label} {names[name]}: no such flags"); continue
        mine = this[name]
        extra = f"; instructions {ins:,} -> {mine[1]:,} ({mine[1]/ins:.2f})" if ins and mine[1] else ""
        print(f"{label} {names[name]}: {rate:,.0f} steps/s = {rate/numpy:,.0f}x numpy; this tree {mine[0]/rate:.2f}x of it{extra}")
PY
