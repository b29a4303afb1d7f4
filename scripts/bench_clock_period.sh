#!/usr/bin/env bash
# Before/after figure of the plant's `clock_period` (docs/transport.md):
# runs loop_bench (three processes, recorder on) alternately with /clock at
# every control step (`clock_period:=0`, the former behaviour) and with the
# default (0.01 s), back to back in one session, printing the load average
# before each run. The plant gets the parameter through a wrapper next to a
# copy of loop_bench (loop_bench starts the binaries beside itself).
#
#   scripts/bench_clock_period.sh [ROUNDS (default 2)] [loop_bench OPTIONS...]
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-2}
shift || true
cargo build --release -q -p plant_node -p allocator_node -p stabilizer_node -p multirotor_bag -p loop_bench
REL=$PWD/target/release
WRAP=$(mktemp -d)
trap 'rm -rf "$WRAP"' EXIT
cp "$REL/loop_bench" "$WRAP/"
for b in allocator_node stabilizer_node bag; do ln -s "$REL/$b" "$WRAP/$b"; done
cat > "$WRAP/plant_node" <<WRAPPER
#!/bin/sh
exec "$REL/plant_node" "\$@" -p clock_period:=0
WRAPPER
chmod +x "$WRAP/plant_node"
for i in $(seq "$ROUNDS"); do
    for variant in every_step default; do
        exe=$REL/loop_bench
        [ "$variant" = every_step ] && exe=$WRAP/loop_bench
        echo "== round $i, /clock $variant, load average $(cut -d' ' -f1-3 /proc/loadavg)" >&2
        scripts/netns "$exe" --only separate --domain-base $((40 + 2 * i)) "$@"
    done
done
