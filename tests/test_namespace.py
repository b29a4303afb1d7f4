"""A plant in a namespace (`-r __ns:=/uav1`): `/clock` and `/tf` stay absolute
(where `use_sim_time`, RViz and Foxglove look), the vehicle's tf frame ids
carry the namespace (`uav1/base_link`, `world` shared), its own topics move
(`/uav1/state`); `/clock` advances every `clock_period` of simulated time."""

from __future__ import annotations

import pytest


def test_clock_and_tf_absolute_frames_prefixed(ros, launch, bins):
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray

    clocks = ros.subscribe(Clock, "/clock")
    tfs = ros.subscribe(TFMessage, "/tf")
    poses = ros.subscribe(PoseStamped, "/uav1/pose")
    markers = ros.subscribe(MarkerArray, "/uav1/markers")
    plant = launch([bins / "plant_node", "--ros-args", "-r", "__ns:=/uav1", "-p", "frame:=hexa",
                    "-p", "mode:=realtime", "-p", "viz_period:=0.05",
                    # alone (no stabilizer): fly the feed-forward, not wait for a command
                    "-p", "wait_for_command:=false"], name="plant_node")
    ros.wait_for(lambda: len(clocks) >= 20 and tfs and poses and markers, 30,
                 what="/clock, /tf, /uav1/pose and /uav1/markers from the plant in /uav1")
    plant.assert_alive()
    names = dict(ros.node.get_topic_names_and_types())
    assert "/uav1/state" in names and "/uav1/clock" not in names and "/uav1/tf" not in names
    # esc_telemetry, imu and state_truth only when asked for
    assert not {"/uav1/esc_telemetry", "/uav1/imu", "/uav1/state_truth"} & set(names), names
    t = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
    steps = [b - a for a, b in zip(t, t[1:])]
    # /clock advances, every clock_period (0.01 s) of simulated time
    assert all(s > 0 for s in steps), t
    assert sorted(steps)[len(steps) // 2] == pytest.approx(0.01, abs=1e-6), steps
    tr = tfs[-1].transforms[0]
    assert (tr.header.frame_id, tr.child_frame_id) == ("world", "uav1/base_link")
    assert poses[-1].header.frame_id == "world"
    assert {m.header.frame_id for m in markers[-1].markers} == {"uav1/base_link"}
