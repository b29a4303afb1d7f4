#!/usr/bin/env bash
# Benchmarks with their baselines in the same run: criterion for the model
# (rhs vs the literal (3.21)-(3.22) form, RK4 steps, allocation, gain), a numpy
# version of the same RK4 step, and `plant_node simulate` end to end; prints ratios.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_python.sh >/dev/null
cargo bench -p multirotor_model --bench model -- --noplot 2>&1 | tee target/bench.txt | grep -E "^[a-z].*|time:"
. install/setup.sh
numpy_json=$(python model/benches/numpy_rk4.py)
cargo build --release -q -p plant_node
start=$(date +%s.%N)
target/release/plant_node simulate --frame hexa --failed 1 --fail-at 0.5 --duration 100 --step 1e-4 --stabilize --json >/dev/null
end=$(date +%s.%N)
python - "$numpy_json" "$start" "$end" <<'PY'
import json, re, sys
numpy = json.loads(sys.argv[1])["numpy_rk4_steps_per_s"]
wall = float(sys.argv[3]) - float(sys.argv[2])
text = open("target/bench.txt").read()
def ns(name):
    m = re.search(re.escape(name) + r"\s*\n?\s*time:\s*\[\S+ \S+ (\S+) (\S+)", text)
    v, unit = float(m.group(1)), m.group(2)
    return v * {"ns": 1, "µs": 1e3, "us": 1e3, "ms": 1e6}[unit]
rk4 = ns("rk4 step, hexa motor 1 failed, stabilized")
open_loop = ns("rk4 step, open loop")
print(f"RK4 steps/s, stabilized: {1e9/rk4:,.0f}; open loop: {1e9/open_loop:,.0f}; numpy same step: {numpy:,.0f}  (ratio {1e9/open_loop/numpy:,.0f}x)")
print(f"rhs: body form {ns('rhs (body-axis form)'):.0f} ns vs literal (3.21)-(3.22) {ns('rhs baseline: literal (3.21)-(3.22)'):.0f} ns (ratio {ns('rhs baseline: literal (3.21)-(3.22)')/ns('rhs (body-axis form)'):.1f}x)")
print(f"allocation solve: {ns('allocation solve, hexa motor 1 failed'):.0f} ns (hexa, motor 1 failed), {ns('allocation solve, quad pitch'):.0f} ns (quad pitch)")
print(f"gain (linearize + controllability + pole placement): {ns('gain: linearize + controllability + pole placement')/1e3:.1f} µs")
print(f"feedback when saturated: {ns('feedback command, saturated (redistribution)'):.0f} ns")
print(f"plant_node simulate end to end: 1,000,000 stabilized steps in {wall:.2f} s = {1e6/wall:,.0f} steps/s")
PY
# the closed loop over DDS: three processes vs one process, with the recorder
scripts/bench_loop.sh --repeat 3
