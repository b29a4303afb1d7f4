"""Nodes that die in flight (issue 5): each node is SIGKILLed and started again
while the vehicle flies, and the others must carry on without a restart.

- stabilizer killed: the realtime plant's command watchdog flies the
  allocation's feed-forward after `command_timeout` and says so; a new
  stabilizer picks the loop up from the latched allocation and the next state.
- allocator killed: a new one republishes the allocation for the current
  fault set and flight state, heard from the user's transient-local
  publishers; a late-joining transient-local subscriber gets it.
- plant killed: a new plant starts again at t = 0 (stamps go back); the
  stabilizer and the allocator go on without a restart and the loop holds.

Build first: cargo build -p plant_node -p allocator_node -p stabilizer_node -p multirotor_launch

The user's fault_set and flight_state publishers here are transient-local
(`latched()`): a node that starts again hears their last message. An rclpy
publisher with the default (volatile) QoS is not heard by a node that
starts after it published (see docs/reliability.md, "When a node dies").

Simulated time is read from the `pose` stamps (every `viz_period` = 5 ms).
"""

from __future__ import annotations

import math
import re
import signal

import pytest

from test_nodes_dds import Track, latest, wait_sim

COMMAND_TIMEOUT = 0.1


def latched():
    """Reliable, transient-local, keep-last 1: what the nodes publish latched
    topics with, and what a user publisher must use to be heard by a node
    that (re)starts later."""
    from rclpy.qos import DurabilityPolicy, QoSProfile

    return QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def plant_cmd(bins, frame, mode, *extra):
    return [bins / "plant_node", "--ros-args", "-p", f"frame:={frame}", "-p", f"mode:={mode}",
            "-p", "lockstep_timeout:=0.2", "-p", "viz_period:=0.005",
            "-p", f"command_timeout:={COMMAND_TIMEOUT}", *extra]


def allocator_cmd(bins, frame):
    return [bins / "allocator_node", "--ros-args", "-p", f"frame:={frame}"]


def stabilizer_cmd(bins, *params):
    return [bins / "stabilizer_node", "--ros-args", *params]


def kill(proc):
    """SIGKILL, as a crash: no clean shutdown, no goodbye to DDS."""
    proc._signal(signal.SIGKILL)
    proc.popen.wait(10)


def tilt(samples):
    return max(max(abs(s[5]), abs(s[6])) for s in samples)


class Rosout:
    """/rosout lines of one node."""

    def __init__(self, ros, name):
        from rcl_interfaces.msg import Log

        self.name = name
        self.lines = ros.subscribe(Log, "/rosout", 100)

    def find(self, pattern, level=None):
        rx = re.compile(pattern)
        for m in self.lines:
            if m.name == self.name and (level is None or m.level == level):
                hit = rx.search(m.msg)
                if hit:
                    return hit
        return None


def fly_with_fault(ros, launch, bins, frame="hexa", mode="realtime", failed=(1,), stabilizer=()):
    """The three nodes, a transient-local fault_set publisher, the fault
    published once both nodes heard the writer; returns what the tests use."""
    from multirotor_msgs.msg import Allocation, FaultSet

    allocations = ros.subscribe(Allocation, "allocation", latched())
    track = Track(ros)
    procs = {
        "plant": launch(plant_cmd(bins, frame, mode), name="plant_node"),
        "allocator": launch(allocator_cmd(bins, frame), name="allocator_node"),
        "stabilizer": launch(stabilizer_cmd(bins, *stabilizer), name="stabilizer_node"),
    }
    faults = ros.publisher(FaultSet, "fault_set", latched())
    ros.wait_for(lambda: allocations, 30, what="a first allocation")
    ros.wait_for(lambda: track.samples, 30, what="the loop to run (pose)")
    ros.wait_for_match(faults, 2, 30)  # plant and allocator
    # with a transient-local writer, the matched readers also get the last
    # sample when they match: publish once and wait for both to log it
    faults.publish(FaultSet(failed_motors=list(failed)))
    label = "{" + ",".join(str(m) for m in failed) + "}"
    procs["plant"].wait_for_output(re.escape(f"fault set {label}"), 15)
    a = ros.wait_for(lambda: latest(allocations, lambda m: list(m.failed_motors) == list(failed)),
                     15, what=f"an allocation for {label}")
    return procs, faults, allocations, track, a


def test_stabilizer_killed_in_flight_plant_falls_back_then_recovers(ros, launch, bins):
    """hexa, motor 1 failed, realtime. SIGKILL the stabilizer: within
    command_timeout (+ one control period) of simulated time after the last
    command the plant says (on /rosout, WARN) that it flies the feed-forward
    of the allocation for {1}, and does: motors 1 and 4 at 0, the others at
    5233.8 rpm (4.50). The vehicle keeps flying (finite state). A new
    stabilizer resynchronizes from the latched allocation and the next state;
    the plant logs that it follows motor_command again and the tilt comes back
    under 0.01 rad (the held hover shows < 0.005 rad; see below)."""
    from rcl_interfaces.msg import Log

    rosout = Rosout(ros, "plant_node")
    # attitude and altitude only: with position hold (the default) the hexa
    # flies back from where the fault's transient took it, tilted (0.02 rad
    # seen 1.5 s after the fault), and the held hover below is not level
    attitude_only = ("-p", "position_hold:=false")
    procs, _, _, track, a = fly_with_fault(ros, launch, bins, stabilizer=attitude_only)
    t_fault = track.t()
    # the physical model (30 ms motor lag, drag) leaves a larger switching
    # transient than the thesis's instantaneous motors (0.14 rad seen 0.3-0.5 s
    # after the fault over DDS): measure the held hover from 1 s after it
    wait_sim(ros, track, t_fault + 1.5)
    before = tilt(track.since(t_fault + 1.0))
    assert before < 0.005, f"tilt {before} rad before the kill"

    t_kill = track.t()
    kill(procs["stabilizer"])
    m = procs["plant"].wait_for_output(
        r"t = ([0-9.]+) s: no motor_command since t = ([0-9.]+) s \(command_timeout 0.1 s\): "
        r"falling back to the feed-forward of the allocation for failed motors \{1\} "
        r"\(type I, [^)]*\): rpm \[([^\]]*)\]", 5)
    t_fall, t_last = float(m.group(1)), float(m.group(2))
    assert t_last >= t_kill - 0.05, (t_last, t_kill)
    assert COMMAND_TIMEOUT - 1e-6 <= t_fall - t_last <= COMMAND_TIMEOUT + 0.002, (t_fall, t_last)
    rpm = [float(x) for x in m.group(3).split(",")]
    assert rpm[0] == 0.0 and abs(rpm[3]) < 0.1
    for j in (1, 2, 4, 5):
        assert rpm[j] == pytest.approx(a.rpm[j], abs=0.1)
    ros.wait_for(lambda: rosout.find(r"falling back to the feed-forward", Log.WARN), 10,
                 what="the fallback warning on /rosout")

    # the feed-forward alone, for 0.5 s of simulated time
    wait_sim(ros, track, t_fall + 0.5)
    alone = track.since(t_fall)
    assert all(all(math.isfinite(x) for x in s) for s in alone)
    ff_tilt = tilt(alone)
    print(f"tilt on the feed-forward alone over 0.5 s: {ff_tilt:.3e} rad")
    assert ff_tilt < 0.05, f"tilt {ff_tilt} rad on the feed-forward"

    procs["stabilizer"] = launch(stabilizer_cmd(bins, *attitude_only), name="stabilizer_node")
    m = procs["plant"].wait_for_output(
        r"t = ([0-9.]+) s: motor_command again after ([0-9.]+) s without: following it", 30)
    t_back = float(m.group(1))
    print(f"stabilizer back after {float(m.group(2)):.3f} s of simulated time")
    wait_sim(ros, track, t_back + 1.0)
    after = tilt(track.since(t_back + 0.5))
    assert after < 0.01, f"tilt {after} rad 0.5 s after the stabilizer came back"
    procs["plant"].assert_alive()
    procs["allocator"].assert_alive()


def test_allocator_restarted_republishes_the_current_allocation(ros, launch, bins):
    """hexa, motor 1 failed and flight_state θ = 0.0873, both from
    transient-local publishers that stay alive. SIGKILL the allocator and
    start a new one: it hears both latched inputs and publishes the
    allocation for {1} at θ = 0.0873 (type I); a transient-local subscriber
    that joins afterwards gets it too. The stabilizer and the plant are not
    restarted and the pitch stays held at 0.0873 rad."""
    from multirotor_msgs.msg import Allocation, FlightState

    procs, _, allocations, track, _ = fly_with_fault(ros, launch, bins)
    flight = ros.publisher(FlightState, "flight_state", latched())
    ros.wait_for_match(flight, 1, 30)

    def heard():
        # again until heard: a sample sent before the RustDDS reader has
        # matched this writer would come only with its next heartbeat (3 s)
        flight.publish(FlightState(theta=0.0873))
        return latest(allocations, lambda m: m.flight_state.theta == 0.0873)

    ros.wait_for(heard, 15, what="an allocation for θ = 0.0873", interval=0.2)
    ros.wait_for(lambda: any(s[5] > 0.08 for s in track.samples), 15, what="the pitch to move")
    t_pitch = next(s[0] for s in track.samples if s[5] > 0.08)
    # the pitch settled (slowest pitch pole −10 s⁻¹), and a flight that has
    # been on for a while (the allocator waits for latched inputs when it
    # joins a flight: clock past 1 s)
    wait_sim(ros, track, max(1.5, t_pitch + 0.6))

    kill(procs["allocator"])
    n = len(allocations)
    t_kill = track.t()
    procs["allocator"] = launch(allocator_cmd(bins, "hexa"), name="allocator_node")
    new = ros.wait_for(lambda: latest(allocations[n:], lambda m: list(m.failed_motors) == [1]
                                      and m.flight_state.theta == 0.0873), 30,
                       what="the new allocator's allocation for {1} at θ = 0.0873")
    assert new.fault_type == Allocation.TYPE_I, new
    # and it published nothing else before (no hover with no fault, which the
    # stabilizer would have flown until the latched inputs came)
    first = allocations[n]
    assert list(first.failed_motors) == [1] and first.flight_state.theta == 0.0873, \
        [(list(m.failed_motors), m.flight_state.theta) for m in allocations[n:]]
    # both latched inputs heard before the first allocation (at once: the
    # vendored RustDDS's pre-emptive ACKNACK makes Fast DDS send a late
    # reader the history now, not at its next heartbeat; else after
    # "joining a flight: waiting")
    procs["allocator"].wait_for_output(
        r"first allocation after [0-9.]+ s \(heard fault_set: true, flight_state: true", 5)

    late_node = ros.create_node("late_joiner")
    late = ros.subscribe(Allocation, "allocation", latched(), node=late_node)
    got = ros.wait_for(lambda: late and late[-1], 15, what="the latched allocation")
    assert list(got.failed_motors) == [1] and got.flight_state.theta == 0.0873, got
    assert got.fault_type == Allocation.TYPE_I

    wait_sim(ros, track, track.t() + 0.5)
    since = track.since(t_kill)
    worst = max(abs(s[5] - 0.0873) for s in since)
    print(f"largest pitch error around the allocator's restart: {worst:.3e} rad")
    assert worst < 0.01
    assert max(abs(s[6]) for s in since) < 0.01
    procs["plant"].assert_alive()
    procs["stabilizer"].assert_alive()
    assert not re.search(r"motor_command again", procs["plant"].output())


def test_plant_restarted_the_others_go_on(ros, launch, bins):
    """hexa, motor 1 failed, realtime. SIGKILL the plant and start a new one
    elsewhere (r = (0, 0, 4) m): its stamps start again from 0. The stabilizer
    and the allocator are not restarted: the new plant hears the latched fault
    set {1} and allocation, the stabilizer notices that time went back, takes
    the new altitude as its reference (else it would pull the vehicle back to
    3 m), and the loop holds: tilt < 0.01 rad, altitude within 0.05 m of 4 m."""
    procs, _, _, track, _ = fly_with_fault(ros, launch, bins)
    wait_sim(ros, track, track.t() + 0.3)
    kill(procs["plant"])
    new_track = Track(ros)
    procs["plant"] = launch(plant_cmd(bins, "hexa", "realtime",
                                      "-p", "initial_position:=[0.0, 0.0, 4.0]"),
                            name="plant_node")
    procs["plant"].wait_for_output(r"fault set \{1\}", 15)
    procs["plant"].wait_for_output(r"first motor_command: following it", 15)
    procs["stabilizer"].wait_for_output(r"simulated time went back from [0-9.]+ s to", 15)
    wait_sim(ros, new_track, 1.5)
    flown = new_track.since(0.0)
    assert all(all(math.isfinite(x) for x in s) for s in flown)
    assert tilt(flown) < 0.01, f"tilt {tilt(flown)} rad"
    alt = max(abs(s[3] - 4.0) for s in flown)
    assert alt < 0.05, f"altitude error {alt} m"
    procs["stabilizer"].assert_alive()
    procs["allocator"].assert_alive()


# --- PX4-style fault sequences ------------------------------------------------------

def fly_sequence(ros, launch, bins, frame, steps, settle=0.5):
    """Fly `steps` (fault sets) in turn in one realtime flight, `settle` s of
    simulated time each. Returns [(fault set, allocation, largest tilt,
    largest altitude error)] up to and including the first infeasible step,
    or the first flown at a point with tilt margin 0 that the allocator's
    search found (a spinning point that holds a fault present from the start
    but flips when struck in flight, docs/physics.md), after which the vehicle
    is not expected to hold."""
    from multirotor_msgs.msg import Allocation, FaultSet

    procs, faults, allocations, track, _ = fly_with_fault(ros, launch, bins, frame=frame,
                                                          failed=steps[0])
    results = []
    for i, step in enumerate(steps):
        if i > 0:
            faults.publish(FaultSet(failed_motors=list(step)))
        a = ros.wait_for(lambda: (allocations[-1] if list(allocations[-1].failed_motors)
                                  == list(step) else None), 15,
                         what=f"the allocation for {step}")
        t0 = track.t()
        if a.fault_type == Allocation.INFEASIBLE or (
                a.operating_point == Allocation.OPERATING_POINT_TILT_MARGIN
                and a.tilt_margin == 0.0):
            results.append((step, a, None, None, None))
            break
        wait_sim(ros, track, t0 + settle)
        window = track.since(t0)
        settled = track.since(t0 + settle - 0.1)
        results.append((step, a, tilt(window), max(abs(s[3] - 3.0) for s in window),
                        tilt(settled)))
    for p in procs.values():
        p.assert_alive()
    for step, a, tl, alt, late in results:
        print(f"{frame} {list(step)}: type {a.fault_type}, largest tilt {tl}, "
              f"altitude error {alt}, tilt at the end {late}")
    return results


def check_holds(results, tilt_limit=0.5, late_limit=0.03, altitude_limit=0.2):
    """Held: the tilt never reaches `tilt_limit`, is back under `late_limit`
    in the last 0.1 s of the step, and the altitude stays within
    `altitude_limit` of 3 m. Over DDS in realtime a fault reaches the plant
    at once but the stabilizer's new law only after the allocator and the
    stabilizer have run: a few ms on an idle machine (largest tilts 1e-6 to
    0.03 rad), but on a loaded one (load 8 on 2 cores) the stabilizer was
    seen 86 ms late and the octo tilted 0.28 rad before it recovered. The
    slowest attitude pole (−10 s⁻¹) takes 0.28 rad to 0.014 rad in 0.3 s."""
    for step, a, tl, alt, late in results:
        if tl is None:
            continue
        assert tl < tilt_limit, f"{list(step)}: tilt {tl} rad"
        assert late < late_limit, f"{list(step)}: tilt {late} rad at the end of the step"
        assert alt < altitude_limit, f"{list(step)}: altitude error {alt} m"


@pytest.mark.parametrize("frame, motors", [("hexa", 6), ("octo", 8)])
def test_px4_each_motor_removed_and_restored_in_one_flight(ros, launch, bins, frame, motors):
    """One flight: motor 1 fails, is restored, motor 2 fails, ..., each for
    0.5 s of simulated time. Every single failure of the hexa and the octo is
    type I (allocator_node solve), so the vehicle holds at every step."""
    from multirotor_msgs.msg import Allocation

    steps = []
    for j in range(1, motors + 1):
        steps += [(j,), ()]
    results = fly_sequence(ros, launch, bins, frame, steps)
    assert [r[0] for r in results] == steps
    for step, a, *_ in results:
        expected = Allocation.TYPE_I if step else Allocation.NONE
        assert a.fault_type == expected, (step, a)
        assert all(a.rpm[j - 1] == 0.0 for j in step)
    check_holds(results)


@pytest.mark.parametrize("frame, steps", [
    ("hexa", [(1,), (1, 3), (1, 2, 3)]),
    ("octo", [(1,), (1, 2), (1, 2, 3)]),
])
def test_px4_motors_lost_one_after_another(ros, launch, bins, frame, steps):
    """One more motor lost at each step: the first two hold (type I). {1,2,3}
    keeping yaw is infeasible for both frames within u_max (allocator_node
    solve: the hexa would need u4 = 1.10e8 rpm², the octo u5 = 1.64e8 rpm²,
    above 1e8), and the allocation's message names the limit. The hexa has no
    other static point: the allocation is infeasible and the stabilizer says
    it has no operating point. The octo, giving up yaw, has static points
    (motors 5, 6, 7 at u_min, tilt margin 0): the allocator flies the spinning
    one the search found (OPERATING_POINT_TILT_MARGIN, docs/physics.md), and
    the stabilizer designs its gain there. (Struck in flight, that point does
    not hold: like a hexa adjacent pair, the three motors must stop from
    hover thrust, and it tumbles; so the flight ends there.)
    The hexa loses 3 before 2: {1,2} does not hold (see the next test)."""
    from multirotor_msgs.msg import Allocation, StabilizerStatus

    statuses = ros.subscribe(StabilizerStatus, "stabilizer/status")
    results = fly_sequence(ros, launch, bins, frame, steps)
    assert [r[0] for r in results] == steps
    last = results[2][1]
    moved = frame == "octo"
    assert [r[1].fault_type for r in results] == [
        Allocation.TYPE_I, Allocation.TYPE_I,
        Allocation.TYPE_II if moved else Allocation.INFEASIBLE]
    check_holds(results[:2])
    assert "u_max" in last.message, last.message
    if moved:
        assert last.operating_point == Allocation.OPERATING_POINT_TILT_MARGIN, last
        assert last.tilt_margin == 0.0 and abs(last.psi_dot_equilibrium) > 1.0, last
        ros.wait_for(lambda: latest(statuses, lambda s: s.controllable and "{1,2,3}" in s.message
                                    and s.operating_point
                                    == Allocation.OPERATING_POINT_TILT_MARGIN), 15,
                     what="the stabilizer to design at the octo's moved point")
    else:
        assert last.operating_point == Allocation.OPERATING_POINT_THESIS, last
        ros.wait_for(lambda: latest(statuses, lambda s: "infeasible" in s.message
                                    and "{1,2,3}" in s.message), 15,
                     what="the stabilizer to say {1,2,3} is infeasible")


@pytest.mark.parametrize("failed", ["1,2", "1,6"])
@pytest.mark.parametrize("offset", ["--dtheta0=0.01", "--dtheta0=-0.01", "--dphi0=0.01", "--dphi0=-0.01"])
def test_hexa_adjacent_pair_cannot_hold_and_lands_gently(bins, failed, offset):
    """hexa {1,2} (and {1,6}) is type I, but hover puts the two motors beside
    the gap at u_min = 0, so a tilt one way can never be taken back, and at
    this drag no relaxed hover exists either (docs/physics.md). So the loop
    says it cannot hold and lands where it is: touchdown at <= 0.5 m/s with a
    tilt below 0.1 rad, from a 0.01 rad tilt of either sign in pitch or roll.
    (This was a strict xfail: the loop tried to take the tilt back and
    drifted to θ = -0.037 rad, -0.75 rad with drag and motor lag.)"""
    import json
    import subprocess

    out = subprocess.run([bins / "plant_node", "simulate", "--frame", "hexa", "--failed", failed,
                          "--stabilize", offset, "--duration", "12", "--step", "5e-4", "--json"],
                         capture_output=True, text=True, timeout=120, check=True)
    v = json.loads(out.stdout)
    assert v["fault_type"] == "I" and v["cannot_hold"], v
    # no static operating point has a margin: the thesis's point is kept
    assert v["method"] == "thesis_q" and v["tilt_margin"] == 0.0, v
    assert v["on_ground"] and v["final"]["position"][2] == 0.0, v
    td = v["touchdown"]
    assert td["impact_speed"] <= 0.5 and td["tilt"] < 0.1, td
    assert v["impact_speed"] == td["impact_speed"]
