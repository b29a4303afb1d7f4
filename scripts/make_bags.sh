#!/usr/bin/env bash
# Regenerates the example bags in bags/ offline (no DDS) from the closed-loop
# model, with the message conversions the nodes use. Extra args go to
# `bag make-examples` (e.g. --rate 100).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -q -p multirotor_bag --bin bag -- make-examples -o bags "$@"
