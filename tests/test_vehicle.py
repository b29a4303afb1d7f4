"""A vehicle file over DDS (docs/vehicle.md): every node given `vehicle`, the
Y6 of vehicles/ flown through the launcher with a motor failed, and the
plant's latched robot_description and /tf_static read with rclpy."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
Y6 = ROOT / "vehicles" / "y6.yaml"


def test_the_y6_flies_a_failure_through_the_launcher(launch, bins, tmp_path):
    p = launch([bins / "multirotor_launch", "--json", "--log-dir", tmp_path / "y6",
                "--vehicle", Y6, "--failed", "2", "--duration", "2"], name="y6")
    rc = p.wait(120)
    out = p.stdout().strip().splitlines()
    assert out, p.tail()
    s = json.loads(out[-1])
    assert rc == 0, s
    assert s["fault_type"] == "I" and s["held"] is True, s
    assert len(s["final"]["rpm"]) == 6 and s["final"]["rpm"][1] == 0.0, s
    assert s["max_tilt_after_fault"] < 0.05, s


def test_robot_description_and_rotor_frames_and_a_motor_the_vehicle_lacks(ros, launch, bins):
    """The plant publishes the URDF (a link per rotor, the vehicle file in it)
    and the rotor frames, latched; a fault set naming motor 7 of a Y6 is
    refused with the reason while the allocation stays."""
    from multirotor_msgs.msg import Allocation, FaultSet
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    desc = ros.subscribe(String, "robot_description", latched)
    static = ros.subscribe(TFMessage, "/tf_static", latched)
    allocations = ros.subscribe(Allocation, "allocation", QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    args = ["--ros-args", "-p", f"vehicle:={Y6}"]
    plant = launch([bins / "plant_node", *args], name="plant")
    alloc = launch([bins / "allocator_node", *args], name="allocator")
    ros.wait_for(lambda: desc and static and allocations, 30, what="robot_description, /tf_static, allocation")
    urdf = desc[-1].data
    assert urdf.count('<link name="rotor_') == 6, urdf
    assert "name: y6" in urdf and "<multirotor_vehicle>" in urdf
    frames = {t.child_frame_id: t for t in static[-1].transforms}
    assert sorted(frames) == [f"rotor_{n}" for n in range(1, 7)], frames
    assert frames["rotor_4"].transform.translation.z == pytest.approx(-0.05)
    a = allocations[-1]
    assert a.frame == "y6" and len(a.rpm) == 6, a
    assert a.operating_point == Allocation.OPERATING_POINT_GENERAL, a
    pub = ros.publisher(FaultSet, "fault_set", latched)
    pub.publish(FaultSet(failed_motors=[7]))
    ros.wait_for(lambda: "motor 7" in alloc.output(), 15, what="the refusal of motor 7")
    assert "numbered 1..=6" in alloc.output()
    pub.publish(FaultSet(failed_motors=[3]))
    got = ros.wait_for(lambda: next((m for m in reversed(allocations) if list(m.failed_motors) == [3]), None),
                       15, what="an allocation for {3}")
    assert got.fault_type == Allocation.TYPE_I, got
    plant.assert_alive()
    alloc.assert_alive()
