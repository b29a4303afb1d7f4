#!/usr/bin/env bash
# Run the pytest suite (tests/) the only allowed way: with install/setup.sh
# sourced and inside scripts/netns (a private, loopback-only network namespace).
#
#   scripts/run_pytests.sh [PYTEST ARGS...]     e.g. -x -k loopback tests/test_harness.py
#
# Runs scripts/setup_python.sh first (well under a second when nothing changed;
# rebuilds multirotor_msgs when a .msg file changed). SKIP_SETUP=1 skips it.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
if [ "${SKIP_SETUP:-0}" != 1 ]; then
    scripts/setup_python.sh
fi
# shellcheck disable=SC1091
. install/setup.sh
exec scripts/netns python -m pytest -c tests/pytest.ini --rootdir tests "$@"
