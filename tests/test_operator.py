"""The operator tool (issue 27, docs/security.md "The operator tool"):
`multirotor_launch pub` and `echo`, unsecured against rclpy, and secured: the
`/operator` enclave fails a motor of a secured realtime node set and reads the
allocation back, while a `fault_set` under the plant's enclave is refused by
local access control."""

from __future__ import annotations

import json

import pytest

import harness
from test_security import secure_env


def run(bins, *args, env=None, timeout=60):
    """multirotor_launch ARGS to its end; one that hangs fails the test with
    its threads' stacks (harness.run_or_stacks)."""
    import os
    full = dict(os.environ)
    full.update(env or {})
    return harness.run_or_stacks([bins / "multirotor_launch", *map(str, args)],
                                 timeout=timeout, env=full)


def test_pub_and_echo_talk_to_rclpy_and_bad_yaml_is_refused(ros, launch, bins):
    from multirotor_msgs.msg import FaultSet
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    # echo (a latched topic of the node set: its type and QoS known) hears rclpy
    echo = launch([bins / "multirotor_launch", "echo", "--once", "--json", "--timeout", "30",
                   "fault_set"], name="echo")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = ros.publisher(FaultSet, "fault_set", qos=latched)
    ros.wait_for_match(pub, 1, 30)
    pub.publish(FaultSet(failed_motors=[2, 5], degraded_motors=[3], effectiveness=[0.6]))
    ros.wait_for(lambda: echo.returncode is not None, 30, what="echo to exit")
    assert echo.returncode == 0, echo.tail()
    got = json.loads(echo.stdout().strip().splitlines()[-1])
    assert got["failed_motors"] == [2, 5] and got["effectiveness"] == [0.6], got

    # pub reaches an rclpy subscription, the fields left out at their defaults
    poses = ros.subscribe(PoseStamped, "goal_pose")
    p = launch([bins / "multirotor_launch", "pub", "-w", "1", "--once", "goal_pose",
                "geometry_msgs/msg/PoseStamped",
                "{header: {frame_id: map}, pose: {position: {x: 1.5, z: 4}}}"], name="pub")
    ros.wait_for(lambda: poses, 30, what="the pose from multirotor_launch pub")
    ros.wait_for(lambda: p.returncode is not None, 30, what="pub to exit")
    assert p.returncode == 0, p.tail()
    m = poses[-1]
    assert (m.header.frame_id, m.pose.position.x, m.pose.position.y, m.pose.position.z,
            m.pose.orientation.w) == ("map", 1.5, 0.0, 4.0, 1.0)

    # refused before any DDS: the field's path named, exit 1
    bad = run(bins, "pub", "--once", "fault_set", "multirotor_msgs/msg/FaultSet",
              "{failed_motors: [300]}")
    assert bad.returncode == 1 and "failed_motors[0]: 300 is out of range for uint8" in bad.stderr
    bad = run(bins, "pub", "--once", "fault_set", "multirotor_msgs/msg/FlightState", "{}")
    assert bad.returncode == 1 and "carries multirotor_msgs/msg/FaultSet" in bad.stderr, bad.stderr


def test_secured_operator_fails_a_motor_and_the_plant_enclave_may_not(launch, bins, keystore):
    env = secure_env(keystore)
    f = ["-p", "frame:=hexa"]
    nodes = [
        launch([bins / "plant_node", "--ros-args", *f, "-p", "mode:=realtime",
                "-p", "wait_for_command:=false"], name="plant_node", env=env),
        launch([bins / "allocator_node", "--ros-args", *f], name="allocator_node", env=env),
    ]
    # the plant's enclave may not write fault_set: refused by its own access
    # control when the writer is made (no message goes out)
    refused = run(bins, "pub", "--enclave", "/plant_node", "--once", "fault_set",
                  "multirotor_msgs/msg/FaultSet", "{failed_motors: [1]}", env=env)
    assert refused.returncode == 1, refused
    assert "Not allowed to create a DataWriter to topic rt/fault_set" in refused.stderr, \
        refused.stderr
    # the operator's may: the plant and the allocator (each reads a latched
    # topic with two readers, a volatile and a transient-local one: four)
    done = run(bins, "pub", "--once", "-w", "4", "fault_set", "multirotor_msgs/msg/FaultSet",
               "{failed_motors: [1]}", env=env)
    assert done.returncode == 0, done.stderr
    # and reads the allocation for it (latched: the last one reaches a late
    # echo; secured, older ones may come first: docs/security.md, "Known")
    echo = run(bins, "echo", "--json", "--timeout", "30", "--count", "8", "allocation",
               env=env)
    assert echo.returncode == 0, echo.stderr
    allocations = [json.loads(line) for line in echo.stdout.splitlines()]
    assert any(a["failed_motors"] == [1] and a["fault_type"] == 1 for a in allocations), \
        allocations
    for p in nodes:
        p.assert_alive()


ROGUE_POLICY = """<policy version="0.2.0"><enclaves><enclave path="/plant_node"><profiles>
<profile ns="/" node="plant_node">
  <topics publish="ALLOW"><topic>fault_set</topic><topic>/rosout</topic>
    <topic>/parameter_events</topic></topics>
  <topics subscribe="ALLOW"><topic>/clock</topic></topics>
  <services reply="ALLOW"><service>plant_node/*</service></services>
</profile></profiles></enclave></enclaves></policy>
"""


def test_a_participant_that_grants_itself_fault_set_is_refused_by_the_others(
        launch, bins, keystore, tmp_path):
    """The plant's identity (a valid certificate of our identity CA) with
    permissions that grant `fault_set` signed by a CA of its own, which its
    enclave names as the permissions CA: its local check passes and it makes
    the writer, but our nodes check its permissions against *their*
    permissions CA and do not match it; the fault set never arrives."""
    import shutil

    rogue_ca = tmp_path / "rogue_ca"
    assert run(bins, "security", "create-keystore", rogue_ca).returncode == 0
    policy = tmp_path / "rogue.policy.xml"
    policy.write_text(ROGUE_POLICY)
    made = run(bins, "security", "create-permission", rogue_ca, "/plant_node", policy)
    assert made.returncode == 0, made.stderr
    rogue = tmp_path / "rogue_keystore"
    shutil.copytree(keystore, rogue)
    enclave, signed = rogue / "enclaves" / "plant_node", rogue_ca / "enclaves" / "plant_node"
    for f in ("permissions_ca.cert.pem", "permissions.p7s", "governance.p7s"):
        shutil.copy(signed / f, enclave / f)

    env = secure_env(keystore)
    plant = launch([bins / "plant_node", "--ros-args", "-p", "frame:=hexa", "-p", "mode:=realtime",
                    "-p", "wait_for_command:=false"], name="plant_node", env=env)
    allocator = launch([bins / "allocator_node", "--ros-args", "-p", "frame:=hexa"],
                       name="allocator_node", env=env)
    # the control: the real operator is matched by both (so they are up): the
    # allocator reads flight_state (latched: two readers), the plant
    # disturbance (a zero wrench changes nothing)
    for topic, kind, readers in (("flight_state", "multirotor_msgs/msg/FlightState", "2"),
                                 ("disturbance", "geometry_msgs/msg/Wrench", "1")):
        ok = run(bins, "pub", "--once", "-w", readers, topic, kind, "{}", env=env)
        assert ok.returncode == 0, ok.stderr
    # the rogue: its writer exists (its own check passed), nobody matches it
    bad = run(bins, "pub", "--enclave", "/plant_node", "--once", "-w", "1", "--wait-timeout", "5",
              "fault_set", "multirotor_msgs/msg/FaultSet", "{failed_motors: [1]}",
              env=secure_env(rogue))
    assert bad.returncode == 1, bad
    assert "0 subscription(s) matched after 5 s, 1 wanted" in bad.stderr, bad.stderr
    plant.assert_alive()
    allocator.assert_alive()
    assert "fault set {1}" not in plant.output()
    assert "failed motors {1}" not in allocator.output()
