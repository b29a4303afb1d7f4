"""rclpy side of ros_common/tests/rclpy/interop.sh: checks the running
echo_fault_set example (Rust, ros2-client) from rclpy. Prints PASS/FAIL lines
and exits non-zero on any failure."""

import os
import sys
import time

import rclpy
from rcl_interfaces.msg import Log
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt32

from multirotor_msgs.msg import FaultSet

NS = os.environ.get("NS", "/")
FQN = NS.rstrip("/") + "/echo_fault_set"

rclpy.init()
n = Node("py_interop", namespace=NS)
ok = True


def check(cond, what):
    global ok
    print(("PASS " if cond else "FAIL ") + what, flush=True)
    ok = ok and cond


def spin_until(pred, timeout=10.0):
    end = time.time() + timeout
    while time.time() < end:
        rclpy.spin_once(n, timeout_sec=0.05)
        if pred():
            return True
    return False


def call(srv_type, name, req):
    cli = n.create_client(srv_type, name)
    if not cli.wait_for_service(timeout_sec=10.0):
        return None
    # wait_for_service does not mean the server has matched this new client
    # yet; a request sent at once can wait for a DDS heartbeat (about 3 s).
    spin_until(lambda: False, 0.5)
    t = time.time()
    fut = cli.call_async(req)
    spin_until(fut.done, 10.0)
    print(f"  {name}: {time.time() - t:.2f} s", flush=True)
    return fut.result()


def set_req(name, ptype, value):
    return SetParameters.Request(parameters=[Parameter(name, ptype, value).to_parameter_msg()])


names = []


def have_node():
    names[:] = n.get_node_names_and_namespaces()
    return ("echo_fault_set", NS) in names


check(spin_until(have_node), f"rclpy sees node echo_fault_set in {NS}: {names}")

logs = []
rosout_qos = QoSProfile(
    depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
n.create_subscription(Log, "/rosout", lambda m: logs.append((m.name, m.msg)), rosout_qos)
got = []
sub = n.create_subscription(UInt32, "fault_set/count", lambda m: got.append(m.data), 10)
pub = n.create_publisher(FaultSet, "fault_set", 10)
check(spin_until(lambda: pub.get_subscription_count() >= 1), "rclpy publisher (default QoS) matched")
check(spin_until(lambda: sub.get_publisher_count() >= 1), "rclpy subscription (default QoS) matched")
spin_until(lambda: False, 0.3)
pub.publish(FaultSet(failed_motors=[1, 3]))
check(spin_until(lambda: len(got) >= 1), f"Rust got rclpy's FaultSet, rclpy got the count: {got}")

r = call(ListParameters, FQN + "/list_parameters", ListParameters.Request())
check(r is not None and "offset" in r.result.names, f"list_parameters: {r and list(r.result.names)}")
r = call(GetParameters, FQN + "/get_parameters", GetParameters.Request(names=["offset"]))
check(r is not None and r.values[0].type == 2 and r.values[0].integer_value == 0, "get offset = 0")
r = call(SetParameters, FQN + "/set_parameters", set_req("offset", Parameter.Type.INTEGER, 100))
check(r is not None and r.results[0].successful, f"set offset = 100: {r and r.results}")
r = call(SetParameters, FQN + "/set_parameters", set_req("offset", Parameter.Type.INTEGER, -5))
check(
    r is not None and not r.results[0].successful and "offset" in r.results[0].reason,
    f"offset = -5 refused: {r and r.results[0].reason}",
)
r = call(SetParameters, FQN + "/set_parameters", set_req("offset", Parameter.Type.DOUBLE, 1.5))
check(r is not None and not r.results[0].successful, f"offset = 1.5 refused: {r and r.results[0].reason}")
r = call(GetParameters, FQN + "/get_parameters", GetParameters.Request(names=["offset"]))
check(r is not None and r.values[0].integer_value == 100, "get offset = 100 after set")
pub.publish(FaultSet(failed_motors=[2]))
check(spin_until(lambda: len(got) >= 2) and got[1] == 102, f"count uses the new offset: {got}")

# A transient-local subscription created now gets the latched count.
late = []
tl = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
n.create_subscription(UInt32, "fault_set/count", lambda m: late.append(m.data), tl)
check(spin_until(lambda: len(late) >= 1) and late[0] == 102, f"late joiner got the latched count: {late}")

check(
    spin_until(lambda: any("fault set [2]" in m for _, m in logs)),
    f"/rosout has the node's lines: {[l for l in logs if 'echo_fault_set' in l[0]][:2]}",
)

n.destroy_node()
rclpy.shutdown()
print("ALL OK" if ok else "SOME FAILED")
sys.exit(0 if ok else 1)
