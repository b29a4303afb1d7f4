"""Position hold, go-to and landing over DDS (docs/position.md).

The three nodes in realtime (the plant paced by the wall clock, as a user
runs them): the hexa loses motor 1, then a `goal_pose` (2, -1, 4) in frame
`world` moves it there, and the `land` service (std_srvs/srv/Trigger) sets
it down where it is at <= 0.5 m/s; the stabilizer's status says where it
holds, how far it has to go and that it landed. A goal in another frame is
refused with the reason in the status.

Simulated time is read from the message stamps. Trajectories come from
`pose` (every 5 ms simulated); `state` is subscribed only for the landing
(its `on_ground` and `impact_speed`).
"""

from __future__ import annotations

import math
import sys

import harness  # noqa: F401  (the fixtures' module)
from harness import ROOT

sys.path.insert(0, str(ROOT / "tests"))

from test_nodes_dds import Track, latest, prime_fault_set, ready, start_nodes, wait_sim  # noqa: E402


def goal(x, y, z, frame="world"):
    from geometry_msgs.msg import PoseStamped

    g = PoseStamped()
    g.header.frame_id = frame
    g.pose.position.x, g.pose.position.y, g.pose.position.z = float(x), float(y), float(z)
    g.pose.orientation.w = 1.0
    return g


def test_hexa_motor_1_fails_goes_to_a_goal_and_lands_there(ros, launch, bins):
    from geometry_msgs.msg import PoseStamped
    from multirotor_msgs.msg import Allocation, FaultSet, MultirotorState, StabilizerStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_srvs.srv import Trigger

    allocations = ros.subscribe(
        Allocation, "allocation", QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    statuses = ros.subscribe(StabilizerStatus, "stabilizer/status")
    track = Track(ros)
    procs = start_nodes(launch, bins, mode="realtime", stabilizer=["-p", "status_period:=0.2"])
    faults = ros.publisher(FaultSet, "fault_set")
    goals = ros.publisher(PoseStamped, "goal_pose")
    ready(ros, track, allocations, faults_pub=faults)
    ros.wait_for_match(goals, 1, 30)
    prime_fault_set(ros, faults, procs)
    faults.publish(FaultSet(failed_motors=[1]))
    a = ros.wait_for(lambda: latest(allocations, lambda m: list(m.failed_motors) == [1]), 15,
                     what="an allocation for {1}")
    assert a.fault_type == Allocation.TYPE_I
    t_fault = track.t()
    wait_sim(ros, track, t_fault + 1.0)
    held = ros.wait_for(lambda: latest(statuses, lambda s: s.position_hold and s.controllable
                                       and s.header.stamp.sec + s.header.stamp.nanosec * 1e-9
                                       > t_fault), 15,
                        what="a status with position hold after the fault")
    start = (held.hold_position.x, held.hold_position.y, held.hold_position.z)

    # a goal in another frame is refused, with the reason in the status
    goals.publish(goal(2.0, -1.0, 4.0, frame="map"))
    refused = ros.wait_for(lambda: latest(statuses, lambda s: s.rejected_input == "goal_pose"), 15,
                           what="the refusal of a goal in frame map")
    assert "frame_id" in refused.rejected_reason, refused.rejected_reason
    assert (refused.hold_position.x, refused.hold_position.y) == start[:2]

    # go to (2, -1, 4): within 0.15 m in 20 s
    goals.publish(goal(2.0, -1.0, 4.0))
    t_goal = track.t()
    moving = ros.wait_for(lambda: latest(statuses, lambda s: s.hold_position.x == 2.0), 15,
                          what="a status holding (2, -1, 4)")
    assert (moving.hold_position.y, moving.hold_position.z) == (-1.0, 4.0)

    def dist(s):
        return math.dist(s[1:4], (2.0, -1.0, 4.0))

    ros.wait_for(lambda: any(dist(s) <= 0.15 for s in track.since(t_goal)), 60,
                 what="the vehicle within 0.15 m of the goal")
    reached = next(s[0] for s in track.since(t_goal) if dist(s) <= 0.15)
    print(f"goal (2, -1, 4) within 0.15 m after {reached - t_goal:.2f} s simulated")
    assert reached - t_goal <= 20.0
    # settled: the status's distance to go below 5 cm (simulated time from the stamps)
    status = ros.wait_for(lambda: latest(statuses, lambda s: s.distance_to_go < 0.05
                                         and s.hold_position.x == 2.0), 30,
                          what="distance_to_go below 0.05 m")
    settled = status.header.stamp.sec + status.header.stamp.nanosec * 1e-9
    print(f"distance_to_go {status.distance_to_go:.3f} m at {settled - t_goal:.2f} s")
    tilt = max(max(abs(s[5]), abs(s[6])) for s in track.since(t_goal))
    assert tilt < 0.2, f"largest tilt {tilt} rad during the move"

    # land: touches down at (2, -1) at <= 0.5 m/s, and the status says landed
    states = ros.subscribe(MultirotorState, "state")
    client = ros.node.create_client(Trigger, "land")
    ros.wait_for(lambda: client.service_is_ready(), 30, what="the land service")
    future = client.call_async(Trigger.Request())
    ros.wait_for(lambda: future.done(), 15, what="the land service's answer")
    answer = future.result()
    assert answer.success, answer.message
    assert "landing" in answer.message, answer.message
    on_ground = ros.wait_for(lambda: latest(states, lambda m: m.on_ground), 60,
                             what="touchdown (state.on_ground)")
    print(f"touchdown at ({on_ground.position.x:.3f}, {on_ground.position.y:.3f}) "
          f"at {on_ground.impact_speed:.3f} m/s")
    assert on_ground.impact_speed <= 0.5, on_ground.impact_speed
    assert math.hypot(on_ground.position.x - 2.0, on_ground.position.y + 1.0) < 0.1
    landed = ros.wait_for(lambda: latest(statuses, lambda s: s.landed), 15,
                          what="a status that says landed")
    assert not landed.landing and landed.hold_position.z == 0.0
    for p in procs:
        p.assert_alive()


def test_foxglove_goal_template_publishes_goals_the_stabilizer_takes():
    """bags/foxglove_goal.json: Publish panels on /goal_pose (frame world, one
    at 4 m, one with z = 0 that keeps the altitude) and a Call Service panel
    on /land (docs/position.md)."""
    import json

    layout = json.loads((ROOT / "bags/foxglove_goal.json").read_text())
    panels = layout["configById"]
    goals = [json.loads(p["value"]) for k, p in panels.items() if k.startswith("Publish!")]
    assert len(goals) == 2
    for k, p in panels.items():
        if k.startswith("Publish!"):
            assert p["topicName"] == "/goal_pose" and p["datatype"] == "geometry_msgs/msg/PoseStamped"
    for g in goals:
        assert g["header"]["frame_id"] == "world"
        assert all(math.isfinite(v) for v in g["pose"]["position"].values())
    assert sorted(g["pose"]["position"]["z"] for g in goals) == [0.0, 4.0]
    assert panels["CallService!land"]["serviceName"] == "/land"
