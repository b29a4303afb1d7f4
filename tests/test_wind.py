"""The plant's `wind` topic over DDS (docs/interfaces.md, docs/disturbance.md).

The three nodes in realtime, the intact hexa holding its position in the
still air of the plant's `wind` parameter. A geometry_msgs/Vector3Stamped on
`wind` (world frame, m/s; published transient-local, as `ros2 topic pub` and
tests/topic_pub.py do) replaces it from its arrival: the vehicle tilts into
the wind and holds its position (the disturbance observer takes the drag
out). A wind that is not finite or above 30 m/s is refused with the reason
in the plant's log, and the last good wind stays: the tilt too.

Simulated time and the attitude are read from `pose` (every 5 ms simulated).
"""

from __future__ import annotations

import math
import sys

import harness  # noqa: F401  (the fixtures' module)
from harness import ROOT

sys.path.insert(0, str(ROOT / "tests"))

from test_nodes_dds import Track, ready, start_nodes, wait_sim  # noqa: E402


def tilt(s):
    """Tilt of body E3 from the vertical (rad) of a Track sample."""
    return math.acos(max(-1.0, min(1.0, math.cos(s[5]) * math.cos(s[6]))))


def wind(x, y, z, frame="world"):
    from geometry_msgs.msg import Vector3Stamped

    m = Vector3Stamped()
    m.header.frame_id = frame
    m.vector.x, m.vector.y, m.vector.z = float(x), float(y), float(z)
    return m


def test_the_wind_topic_replaces_the_parameter_and_a_bad_wind_is_refused(ros, launch, bins):
    from geometry_msgs.msg import Vector3Stamped
    from multirotor_msgs.msg import Allocation
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    allocations = ros.subscribe(
        Allocation, "allocation", QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    track = Track(ros)
    procs = start_nodes(launch, bins, mode="realtime")
    plant = procs[0]
    pub = ros.publisher(Vector3Stamped, "wind", QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
        reliability=ReliabilityPolicy.RELIABLE))
    ready(ros, track, allocations)
    ros.wait_for_match(pub, 1, 30)
    wait_sim(ros, track, track.t() + 1.0)
    start = track.samples[-1]
    still = track.since(track.t() - 0.5)
    assert max(tilt(s) for s in still) < 0.01, "level in still air"

    pub.publish(wind(4.0, 0.0, 0.0))
    plant.wait_for_output(r"from the wind topic", timeout=15)
    t_wind = track.t()
    wait_sim(ros, track, t_wind + 4.0)
    late = track.since(t_wind + 3.0)
    tilted = min(tilt(s) for s in late)
    assert tilted > 0.03, f"tilt {tilted} rad into a 4 m/s wind"
    drift = max(math.hypot(s[1] - start[1], s[2] - start[2]) for s in late)
    assert drift < 0.5, f"{drift} m from where it held"

    # refused, with the reason; the last good wind stays
    pub.publish(wind(float("nan"), 0.0, 0.0))
    plant.wait_for_output(r"refusing wind .*not finite", timeout=15)
    pub.publish(wind(40.0, 0.0, 0.0))
    plant.wait_for_output(r"refusing wind .*above the largest wind taken, 30 m/s", timeout=15)
    pub.publish(wind(3.0, 0.0, 0.0, frame="base_link"))
    plant.wait_for_output(r"refusing wind .*world frame", timeout=15)
    t_bad = track.t()
    wait_sim(ros, track, t_bad + 1.5)
    after = track.since(t_bad + 0.5)
    assert min(tilt(s) for s in after) > 0.8 * tilted, "still tilted into the last good wind"
    assert len(plant.stderr().split("from the wind topic")) == 2, "one wind taken"
