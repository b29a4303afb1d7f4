"""A safe start and goals that behave, over DDS in real time (issue 21).

The three nodes just started in realtime, as a user or a script starts them:

1. motor 1 of the hexa fails in the first 20 ms of `state`: the plant holds
   its initial state (`state.waiting_for_command`) until the stabilizer's
   first `motor_command`, so the vehicle never flies open loop: it stays
   within 0.2 m of its start and below 0.1 rad of tilt;
2. the goal (2, -1, 4) repeated at 2 Hz (`ros2 topic pub` without `--once`)
   is one goal: within 0.15 m in <= 8 s, no overshoot beyond 0.15 m after,
   and as fast (+-10 %) as the way back to the start published once;
3. a second, different goal sent while a move is under way goes on from the
   setpoint's velocity (`stabilizer/status.setpoint_velocity`): no stop.

Simulated time is read from the message stamps.
"""

from __future__ import annotations

import math
import sys

import harness  # noqa: F401  (the fixtures' module)
from harness import ROOT

sys.path.insert(0, str(ROOT / "tests"))

from test_nodes_dds import euler, latest, start_nodes  # noqa: E402
from test_position import goal  # noqa: E402


def stamp(m):
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def test_safe_start_repeated_goals_and_a_goal_changed_in_flight(ros, launch, bins):
    from geometry_msgs.msg import PoseStamped
    from multirotor_msgs.msg import FaultSet, MultirotorState, StabilizerStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    faults = ros.publisher(FaultSet, "fault_set", latched)
    goals = ros.publisher(PoseStamped, "goal_pose")
    statuses = ros.subscribe(StabilizerStatus, "stabilizer/status")
    states = []
    first_state_wall = []

    def on_state(m):
        if not states:
            # the fault as soon as `state` flows (what a script does)
            faults.publish(FaultSet(failed_motors=[1]))
            first_state_wall.append(ros.node.get_clock().now().nanoseconds * 1e-9)
        p = m.position
        _, theta, phi = euler(m.orientation)
        states.append((stamp(m), p.x, p.y, p.z, theta, phi, m.waiting_for_command))

    ros.node.create_subscription(MultirotorState, "state", on_state, 1000)
    procs = start_nodes(launch, bins, mode="realtime", stabilizer=["-p", "status_period:=0.05"])

    # 1. the start: held until the first command, then no excursion
    ros.wait_for(lambda: states, 30, what="the first state")
    start = states[0][1:4]
    assert states[0][6], "the first state says waiting_for_command"
    ros.wait_for(lambda: any(not s[6] for s in states), 30, what="the plant flying (a command)")
    waited = [s for s in states if s[6]]
    assert all(s[0] == 0.0 and s[1:4] == start for s in waited), "held at t = 0 while waiting"
    ros.wait_for(lambda: states[-1][0] >= 4.0, 30, what="4 s of simulated flight")
    flown = [s for s in states if not s[6]]
    excursion = max(math.dist(s[1:4], start) for s in flown)
    tilt = max(max(abs(s[4]), abs(s[5])) for s in flown)
    print(f"start: {len(waited)} states waiting for the first command; motor 1 failed in the "
          f"first state; largest excursion {excursion:.3f} m, tilt {tilt:.4f} rad over 4 s")
    assert excursion <= 0.2, excursion
    assert tilt < 0.1, tilt
    ros.wait_for(lambda: "first motor_command" in procs[0].stderr(), 5,
                 what="the plant's log of its first command")

    def reach(target, t0, timeout, repeat=None):
        """Simulated seconds from t0 until within 0.15 m of target."""
        def near():
            if repeat is not None:
                repeat()
            return next((s[0] for s in states if s[0] >= t0
                         and math.dist(s[1:4], target) <= 0.15), None)
        t = ros.wait_for(near, timeout, what=f"within 0.15 m of {target}", interval=0.5)
        return t - t0

    # 2. the goal (2, -1, 4) repeated at 2 Hz: one goal
    a = (2.0, -1.0, 4.0)
    goals.publish(goal(*a))
    t_a = states[-1][0]
    t_repeated = reach(a, t_a, 40, repeat=lambda: goals.publish(goal(*a)))
    t_reached = states[-1][0]
    # keep repeating for 3 s: no overshoot, no restarted move
    end = t_reached + 3.0
    ros.wait_for(lambda: (goals.publish(goal(*a)), states[-1][0] >= end)[1], 30,
                 what="3 s after reaching the goal", interval=0.5)
    after = max(math.dist(s[1:4], a) for s in states if t_reached + 0.5 <= s[0] <= end)
    # back to the start, published once: the time a single publish takes
    goals.publish(goal(*start))
    t_b = states[-1][0]
    t_single = reach(start, t_b, 40)
    print(f"goal repeated at 2 Hz: within 0.15 m after {t_repeated:.2f} s, then at most "
          f"{after:.3f} m off; the same distance back, published once: {t_single:.2f} s")
    assert t_repeated <= 8.0, t_repeated
    assert after <= 0.15, after
    assert abs(t_repeated / t_single - 1.0) <= 0.10, (t_repeated, t_single)
    log = procs[2].stderr()
    assert log.count("goal (2.00, -1.00, 4.00) m") == 1, "a repeated goal is not logged again"

    # 3. a goal changed in flight: the setpoint's velocity goes on
    c, d = (1.5, 1.5, 3.5), (-1.0, 1.0, 3.0)
    goals.publish(goal(*c))
    t_c = states[-1][0]
    ros.wait_for(lambda: states[-1][0] >= t_c + 1.5, 30, what="1.5 s into the move")
    goals.publish(goal(*d))
    t_d = states[-1][0]
    ros.wait_for(lambda: states[-1][0] >= t_d + 1.5, 30, what="1.5 s after the new goal")
    around = [(stamp(s), s.setpoint_velocity) for s in statuses
              if t_d - 1.0 <= stamp(s) <= t_d + 1.0 and s.position_hold]
    around.sort(key=lambda x: x[0])
    assert len(around) >= 10, f"{len(around)} statuses around the new goal"
    speeds = [math.sqrt(v.x ** 2 + v.y ** 2 + v.z ** 2) for _, v in around]
    jumps = [math.dist((v.x, v.y, v.z), (w.x, w.y, w.z)) / max(t1 - t0, 1e-3)
             for (t0, v), (t1, w) in zip(around, around[1:])]
    print(f"goal changed in flight: setpoint speed {min(speeds):.3f}..{max(speeds):.3f} m/s "
          f"over +-1 s, largest change {max(jumps):.2f} m/s^2")
    assert min(speeds) > 0.1, "the setpoint stopped at the new goal"
    assert max(jumps) < 2.0, "the setpoint's velocity jumped"
    last = latest(statuses, lambda s: s.hold_position.x == d[0])
    assert last is not None and (last.hold_position.y, last.hold_position.z) == d[1:]
    for p in procs:
        p.assert_alive()
