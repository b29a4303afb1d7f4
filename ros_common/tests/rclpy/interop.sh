#!/usr/bin/env bash
# Interop of the echo_fault_set example with rclpy, by hand:
#   cargo build -p multirotor_ros --example echo_fault_set
#   scripts/netns ros_common/tests/rclpy/interop.sh            # namespace /, domain 0
#   scripts/netns env ROS_DOMAIN_ID=17 NS=/demo ros_common/tests/rclpy/interop.sh
# Needs scripts/setup_python.sh to have run. Prints PASS/FAIL per check.
set -u
if [ "${MULTIROTOR_NETNS:-}" != 1 ]; then
    echo "run me under scripts/netns" >&2
    exit 2
fi
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
. install/setup.sh
NS=${NS:-/}
export NS
target/debug/examples/echo_fault_set --ros-args -r "__ns:=$NS" > /tmp/echo_fault_set.$$.log 2>&1 &
EP=$!
python "$ROOT/ros_common/tests/rclpy/interop.py"
rc=$?
kill -INT $EP
wait $EP
erc=$?
echo "echo_fault_set exited with $erc after SIGINT; its log:"
cat /tmp/echo_fault_set.$$.log
rm -f /tmp/echo_fault_set.$$.log
[ $erc -eq 0 ] || rc=1
exit $rc
