"""The three node processes over DDS, driven and observed from rclpy.

Build the binaries first (the tests fail clearly if they are missing):

    cargo build --release -p plant_node -p allocator_node -p stabilizer_node -p multirotor_launch
    scripts/run_pytests.sh tests/test_nodes_dds.py tests/test_nodes_launch.py

Every test starts its own plant_node, allocator_node and stabilizer_node on
its own ROS_DOMAIN_ID. Simulated time is always read from the message
stamps, never from the wall clock. The plant runs in lockstep (one control
period per motor_command, much faster than the wall clock in release
builds) where only the end result matters, and in realtime where the test
reads a trajectory: in lockstep Python cannot keep up with the poses and
the reliable keep-last writer drops some. Trajectories
are read from `pose` (published every `viz_period` = 5 ms of simulated time)
rather than from `state` (every 1 ms), to keep Python's share of the two cores
small.

The fault tests run the plant in realtime: a fault set reaches the plant
and the allocator at once, but the stabilizer's new law only after the
allocator has solved and published (a few ms); in lockstep the plant, which
waits for nobody but the stabilizer, would fly many simulated milliseconds
on the old law in that time (the quad does not survive 0.1 s of it). The
launcher's lockstep relay (test_nodes_launch.py) is the reproducible way.

`topic_pub.py --once` is a one-shot publisher with the default keep-alive:
the RustDDS reader may learn of a newly started rclpy writer later than the
writer learns of it; the vendored RustDDS keeps such early DATA until the
match (docs/transport.md). The fault tests still make sure both readers
have matched before the fault (prime_fault_set), so that the fault's time
is known.
"""

from __future__ import annotations

import math
import re
import sys

import pytest

import harness
from harness import ROOT

TOPIC_PUB = str(ROOT / "tests" / "topic_pub.py")
G = 9.80665
sys.path.insert(0, str(ROOT / "tests"))


def start_nodes(launch, bins, *, frame="hexa", mode="lockstep", plant=(), allocator=(),
                stabilizer=()):
    """plant_node, allocator_node, stabilizer_node with `frame`."""
    f = ["-p", f"frame:={frame}"]
    procs = [
        launch([bins / "plant_node", "--ros-args", *f, "-p", f"mode:={mode}",
                "-p", "lockstep_timeout:=0.2", "-p", "viz_period:=0.005", *plant],
               name="plant_node"),
        launch([bins / "allocator_node", "--ros-args", *f, *allocator], name="allocator_node"),
        launch([bins / "stabilizer_node", "--ros-args", *stabilizer], name="stabilizer_node"),
    ]
    return procs


def euler(q):
    """(psi, theta, phi) of the quaternion of B = R_psi R_theta R_phi (2.6)."""
    w, x, y, z = q.w, q.x, q.y, q.z
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - x * z))))
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return psi, theta, phi


class Track:
    """Poses as (t, x, y, z, psi, theta, phi) tuples."""

    def __init__(self, ros):
        from geometry_msgs.msg import PoseStamped

        self.samples = []
        ros.node.create_subscription(PoseStamped, "pose", self._on, 100)

    def _on(self, m):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        p = m.pose.position
        self.samples.append((t, p.x, p.y, p.z, *euler(m.pose.orientation)))

    def t(self):
        return self.samples[-1][0] if self.samples else -1.0

    def since(self, t0, t1=math.inf):
        return [s for s in self.samples if t0 <= s[0] <= t1]


def wait_sim(ros, track, t, timeout=60.0):
    ros.wait_for(lambda: track.t() >= t, timeout, what=f"simulated time {t:.3f} s on pose")


def latest(received, pred=lambda m: True):
    for m in reversed(received):
        if pred(m):
            return m
    return None


def ready(ros, track, allocations, faults_pub=None, flight_pub=None):
    """Wait until the loop runs and the publishers matched the nodes."""
    ros.wait_for(lambda: allocations, 30, what="a first allocation")
    ros.wait_for(lambda: track.samples, 30, what="the loop to run (pose)")
    if faults_pub is not None:
        ros.wait_for_match(faults_pub, 2, 30)  # plant and allocator
    if flight_pub is not None:
        ros.wait_for_match(flight_pub, 1, 30)  # allocator


def prime_fault_set(ros, pub, procs):
    """Publish the empty fault set (a no-op at start) until the plant and the
    allocator both log it: then both RustDDS readers have matched this
    writer, and the fault that follows reaches both at once. (The test's
    publisher may have matched one node's reader before the other's: a
    volatile sample published in between never reaches the later one.)"""
    from multirotor_msgs.msg import FaultSet

    def both_heard():
        pub.publish(FaultSet(failed_motors=[]))
        return (re.search(r"fault set \{\}", procs[0].stderr())
                and re.search(r"failed motors \{\}: type", procs[1].stderr()))

    ros.wait_for(both_heard, 30, what="plant and allocator to hear the fault_set writer",
                 interval=0.2)


def test_nodes_appear_with_their_topics(ros, launch, bins):
    start_nodes(launch, bins)
    for name in ("plant_node", "allocator_node", "stabilizer_node"):
        ros.wait_for_node(name, timeout=30)
    expected = {
        "/state": "multirotor_msgs/msg/MultirotorState",
        "/motor_command": "multirotor_msgs/msg/MotorSpeeds",
        "/allocation": "multirotor_msgs/msg/Allocation",
        "/fault_set": "multirotor_msgs/msg/FaultSet",
        "/flight_state": "multirotor_msgs/msg/FlightState",
        "/stabilizer/status": "multirotor_msgs/msg/StabilizerStatus",
        "/disturbance": "geometry_msgs/msg/Wrench",
        "/clock": "rosgraph_msgs/msg/Clock",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/pose": "geometry_msgs/msg/PoseStamped",
        "/markers": "visualization_msgs/msg/MarkerArray",
    }

    def all_there():
        topics = dict(ros.node.get_topic_names_and_types())
        return all(t in topics and ty in topics[t] for t, ty in expected.items())

    ros.wait_for(all_there, 30, what=f"topics {sorted(expected)}")
    pubs = {i.node_name for i in ros.node.get_publishers_info_by_topic("/state")}
    subs = {i.node_name for i in ros.node.get_subscriptions_info_by_topic("/state")}
    assert "plant_node" in pubs and "stabilizer_node" in subs
    pubs = {i.node_name for i in ros.node.get_publishers_info_by_topic("/motor_command")}
    assert pubs == {"stabilizer_node"}
    pubs = {i.node_name for i in ros.node.get_publishers_info_by_topic("/allocation")}
    assert pubs == {"allocator_node"}


def test_hexa_motor_1_fails_type_i_and_keeps_hover(ros, launch, bins):
    """fault_set {failed_motors: [1]} (the README's YAML, through topic_pub.make_message)
    → type I with ω2,3,5,6 = 5233.8205 rpm, ω1 = ω4 = 0 (4.50), and the
    stabilizer keeps the hover: tilt < 0.05 rad, altitude within 0.2 m."""
    from multirotor_msgs.msg import Allocation, FaultSet
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from topic_pub import make_message

    allocations = ros.subscribe(
        Allocation, "allocation", QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    track = Track(ros)
    procs = start_nodes(launch, bins, mode="realtime")
    pub = ros.publisher(FaultSet, "fault_set")
    ready(ros, track, allocations, faults_pub=pub)
    prime_fault_set(ros, pub, procs)
    assert allocations[-1].fault_type == Allocation.NONE
    t_fault = track.t()
    pub.publish(make_message("multirotor_msgs/msg/FaultSet", "{failed_motors: [1]}"))
    a = ros.wait_for(lambda: latest(allocations, lambda m: list(m.failed_motors) == [1]), 15,
                     what="an allocation for {1}")
    assert a.fault_type == Allocation.TYPE_I, a
    assert a.frame == "hexa"
    for j in (1, 2, 4, 5):
        assert a.rpm[j] == pytest.approx(5233.8205, abs=1e-3), list(a.rpm)
    assert a.rpm[0] == 0.0 and abs(a.rpm[3]) < 1e-3, list(a.rpm)
    wait_sim(ros, track, t_fault + 2.0)
    after = track.since(t_fault)
    tilt = max(max(abs(s[5]), abs(s[6])) for s in after)
    alt = max(abs(s[3] - 3.0) for s in after)
    assert tilt < 0.05, f"largest tilt {tilt} rad"
    assert alt < 0.2, f"largest altitude error {alt} m"


def test_quad_motor_2_fails_type_ii_yaw_spins_attitude_held(ros, launch, bins):
    """quad fault_set [2] → type II: yaw is given up, ψ̈ = −12.337 rad/s² (4.40)
    at ψ̇ = 0, pitch and roll held (after the switching transient, see below).
    With the physical model's drag (the default) the spin settles at the
    allocation's ψ̇* = −7.933 rad/s instead of accelerating for ever, and the
    stabilizer holds the attitude linearized at that spin (docs/physics.md)."""
    from multirotor_msgs.msg import Allocation, FaultSet

    allocations = ros.subscribe(Allocation, "allocation")
    track = Track(ros)
    # attitude and altitude only: with position hold (the default) the quad
    # flies back to where the roll transient took it, tilted up to the
    # position loop's 0.15 rad (tests/test_position.py, docs/position.md)
    procs = start_nodes(launch, bins, frame="quad", mode="realtime",
                        stabilizer=["-p", "position_hold:=false"])
    pub = ros.publisher(FaultSet, "fault_set")
    ready(ros, track, allocations, faults_pub=pub)
    prime_fault_set(ros, pub, procs)
    t_fault = track.t()
    pub.publish(FaultSet(failed_motors=[2]))
    a = ros.wait_for(lambda: latest(allocations, lambda m: list(m.failed_motors) == [2]), 15,
                     what="an allocation for {2}")
    assert a.fault_type == Allocation.TYPE_II
    assert a.psi_ddot == pytest.approx(-12.337, abs=1e-3)
    assert a.psi_dot_equilibrium == pytest.approx(-7.933, abs=1e-3)
    assert a.rpm[1] == 0.0
    wait_sim(ros, track, t_fault + 5.0)
    after = track.since(t_fault)
    # Over DDS the plant loses motor 2 a few ms before the stabilizer has the
    # type II law (allocator → stabilizer), and the quad tilts meanwhile
    # (0.08-0.2 rad seen; 0 with the launcher's lockstep relay, which switches
    # both at the same step). Then the attitude must come back and stay.
    # With the physical model's 30 ms motor lag, motor 4 spins down while
    # nothing can oppose its roll torque, so the quad rolls until the spin's
    # gyroscopic coupling takes the tilt back (0.5 rad in lockstep, 0.84 rad
    # seen over DDS; the thesis's instantaneous motors gave 0.08-0.2 rad).
    tilt = max(max(abs(s[5]), abs(s[6])) for s in after)
    assert tilt < 1.2, f"largest tilt {tilt} rad"
    print(f"quad {{2}} over DDS: largest tilt {tilt:.3f} rad after the fault")
    # Settled from 4 s after the fault. On the linear law's path the tilt
    # decays about 3.7-fold a second (0.035, 0.010, 0.003 rad in the 2nd, 3rd
    # and 4th second after the fault). A command a little late on a busy
    # machine makes the roll transient cross the upset threshold (4 rad/s
    # across the thrust axis, docs/recovery.md): the recovery law hands back
    # to K about 1.5 s after the fault, and 3 s after it the tilt was still
    # 0.030-0.032 rad (2 runs of 12 beside a CPU hog). With the threshold
    # lowered to 3 rad/s to force that path: 0.0028-0.0045 rad 4-5 s after.
    settled = track.since(t_fault + 4.0)
    late = max(max(abs(s[5]), abs(s[6])) for s in settled)
    print(f"quad {{2}} over DDS: tilt {late:.4f} rad 4-5 s after the fault")
    assert late < 0.02, f"tilt {late} rad 4 s after the fault"
    # the roll costs some altitude (0.21 m seen; 0.2 m bound with instantaneous motors)
    assert max(abs(s[3] - 3.0) for s in after) < 0.5
    # and the yaw does spin up: the yaw rate grows as ψ̈ says (sampled via unwrapped ψ)
    psis = [s[4] for s in after]
    unwrapped = [psis[0]]
    for p in psis[1:]:
        d = p - unwrapped[-1]
        d = (d + math.pi) % (2 * math.pi) - math.pi
        unwrapped.append(unwrapped[-1] + d)
    assert unwrapped[-1] < -5.0, f"ψ only reached {unwrapped[-1]} rad"
    # and settles at ψ̇* (time constant I33/γ = 0.64 s): over the last second
    # the mean yaw rate is within 5 % of it, not the thesis's ψ̈ t ≈ −40 rad/s
    ts = [s[0] for s in after]
    k = next(i for i, t in enumerate(ts) if t >= ts[-1] - 1.0)
    rate = (unwrapped[-1] - unwrapped[k]) / (ts[-1] - ts[k])
    assert rate == pytest.approx(a.psi_dot_equilibrium, rel=0.05), f"yaw rate {rate} rad/s"


def test_flight_state_pitch_accelerates_along_r1(ros, launch, bins):
    """`flight_state {theta: 0.0873}` (the README's YAML, published by topic_pub.py as
    a separate process): the vehicle holds θ = 0.0873 rad at constant altitude,
    so it accelerates along r1 at r̈1 = g tan θ = 0.858 m/s² (r1 = ½ g tan θ t²).

    r̈1 is the second coefficient of a least-squares parabola through r1(t)
    over 1 s, starting 1 s after the command: by then the pitch transient
    (slowest pole −10 s⁻¹, e^−10 ≈ 5e-5) and the altitude one (−2 s⁻¹: e^−2 of a
    dip of a few mm) are over, and the samples are exact (no noise), so 2 %
    leaves room only for what remains of the altitude transient (a vertical
    error ε changes the thrust by ~ε·k_p, here well under 1 %)."""
    from multirotor_msgs.msg import Allocation

    allocations = ros.subscribe(Allocation, "allocation")
    track = Track(ros)
    # r̈1 = g tan θ is the thesis's drag-free number: the nodes run without drag
    no_drag = ("-p", "drag:=false")
    start_nodes(launch, bins, mode="realtime", plant=no_drag, allocator=no_drag, stabilizer=no_drag)
    ready(ros, track, allocations)
    t_cmd = track.t()
    p = launch([sys.executable, TOPIC_PUB, "--once", "-w", "1", "flight_state",
                "multirotor_msgs/msg/FlightState", "{theta: 0.0873}"], name="topic_pub")
    a = ros.wait_for(lambda: latest(allocations, lambda m: m.flight_state.theta == 0.0873), 30,
                     what="an allocation for theta = 0.0873")
    assert a.fault_type == Allocation.NONE
    assert p.wait(30) == 0
    # the command took effect somewhere after t_cmd: find when θ first moved
    ros.wait_for(lambda: any(s[5] > 0.01 for s in track.since(t_cmd)), 30,
                 what="the pitch to move")
    start = next(s[0] for s in track.since(t_cmd) if s[5] > 0.01)
    wait_sim(ros, track, start + 2.05)
    window = track.since(start + 1.0, start + 2.0)
    assert len(window) > 50
    assert all(abs(s[5] - 0.0873) < 2e-3 for s in window), "pitch not held"
    assert all(abs(s[3] - 3.0) < 0.05 for s in window), "altitude not held"
    # least squares r1 = c0 + c1 τ + c2 τ², τ = t − t_mid
    tm = sum(s[0] for s in window) / len(window)
    rows = [(1.0, s[0] - tm, (s[0] - tm) ** 2) for s in window]
    ys = [s[1] for s in window]
    ata = [[sum(r[i] * r[j] for r in rows) for j in range(3)] for i in range(3)]
    aty = [sum(r[i] * y for r, y in zip(rows, ys)) for i in range(3)]
    c = solve3(ata, aty)
    accel = 2.0 * c[2]
    expected = G * math.tan(0.0873)
    assert accel == pytest.approx(expected, rel=0.02), f"r̈1 = {accel}, g tan θ = {expected}"


def solve3(a, b):
    """Gaussian elimination of a 3 × 3 system."""
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for i in range(3):
        piv = max(range(i, 3), key=lambda r: abs(m[r][i]))
        m[i], m[piv] = m[piv], m[i]
        for r in range(i + 1, 3):
            f = m[r][i] / m[i][i]
            for k in range(i, 4):
                m[r][k] -= f * m[i][k]
    x = [0.0] * 3
    for i in (2, 1, 0):
        x[i] = (m[i][3] - sum(m[i][k] * x[k] for k in range(i + 1, 3))) / m[i][i]
    return x


def test_torque_impulse_is_rejected_within_the_pole_time(ros, launch, bins):
    """A roll torque of 1 Nm for 20 ms (`disturbance_duration`) tilts the intact
    hexa; with the roll poles −20, −10 the response to the impulse is
    φ(t) ∝ e^−10t − e^−20t, which peaks after ln 2 / 10 ≈ 0.07 s and falls below
    5 % of its peak after ≈ 0.44 s. Checked: the peak is between 0.01 and
    0.05 rad, comes within 0.15 s, and |φ| < 10 % of it 0.6 s after the impulse."""
    from geometry_msgs.msg import Wrench
    from multirotor_msgs.msg import Allocation

    allocations = ros.subscribe(Allocation, "allocation")
    track = Track(ros)
    # the attitude loop's response alone: with position hold (the default) the
    # roll also tilts back towards where the impulse pushed the hexa (3.7 mrad
    # 0.6 s after, docs/position.md)
    start_nodes(launch, bins, mode="realtime", plant=["-p", "disturbance_duration:=0.02"],
                stabilizer=["-p", "position_hold:=false"])
    pub = ros.publisher(Wrench, "disturbance")
    ready(ros, track, allocations)
    ros.wait_for_match(pub, 1, 30)
    wait_sim(ros, track, track.t() + 0.2)
    t_pub = track.t()
    w = Wrench()
    w.torque.x = 1.0
    pub.publish(w)
    ros.wait_for(lambda: any(abs(s[6]) > 1e-4 for s in track.since(t_pub)), 30,
                 what="the roll to move")
    t_imp = next(s[0] for s in track.since(t_pub) if abs(s[6]) > 1e-4) - 0.005
    wait_sim(ros, track, t_imp + 1.0)
    after = track.since(t_imp)
    peak_t, peak = max(((s[0], abs(s[6])) for s in after), key=lambda x: x[1])
    assert 0.01 < peak < 0.05, f"peak roll {peak} rad"
    assert peak_t - t_imp < 0.15, f"peak {peak_t - t_imp:.3f} s after the impulse"
    late = [abs(s[6]) for s in track.since(t_imp + 0.02 + 0.6)]
    assert late and max(late) < 0.1 * peak, f"roll {max(late)} rad 0.6 s after, peak {peak}"
    assert max(abs(s[3] - 3.0) for s in after) < 0.05


def test_poles_through_the_parameter_service(ros, launch, bins):
    """`poles` set through /stabilizer_node/set_parameters: K is designed again
    and stabilizer/status shows the new closed-loop poles."""
    from multirotor_msgs.msg import StabilizerStatus
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    statuses = ros.subscribe(StabilizerStatus, "stabilizer/status")
    start_nodes(launch, bins)
    ros.wait_for(lambda: latest(statuses, lambda s: s.controllable), 30,
                 what="a controllable status")
    s = latest(statuses, lambda s: s.controllable)
    assert sorted(round(p, 6) for p in s.closed_loop_poles_real) == \
        [-20, -20, -10, -10, -4, -4, -2, -2]
    assert s.gain_rows == 6 and s.gain_cols == 8 and len(s.gain) == 48
    client = ros.node.create_client(SetParameters, "/stabilizer_node/set_parameters")
    ros.wait_for(lambda: client.service_is_ready(), 30, what="the set_parameters service")

    def set_poles(values):
        req = SetParameters.Request()
        req.parameters = [Parameter(name="poles", value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=values))]
        fut = client.call_async(req)
        ros.wait_for(lambda: fut.done(), 15, what="set_parameters to answer")
        return fut.result().results[0]

    bad = set_poles([1.0, -15.0])
    assert not bad.successful and "poles" in bad.reason
    n = len(statuses)
    ok = set_poles([-30.0, -15.0])
    assert ok.successful, ok.reason
    new = ros.wait_for(lambda: latest(statuses[n:], lambda s: any(
        abs(p + 30) < 1e-6 for p in s.closed_loop_poles_real)), 15, what="the new poles")
    assert sorted(round(p, 6) for p in new.closed_loop_poles_real) == \
        [-30, -30, -30, -15, -15, -15, -4, -2]
    assert all(abs(i) < 1e-9 for i in new.closed_loop_poles_imag)


def test_bad_input_is_ignored_and_the_loop_goes_on(ros, launch, bins):
    """An unknown motor, a NaN flight state, θ = π/2 and a wrong-length command
    are refused with a log line; the nodes stay up and the allocation stays."""
    from multirotor_msgs.msg import Allocation, FaultSet, FlightState, MotorSpeeds

    allocations = ros.subscribe(Allocation, "allocation")
    track = Track(ros)
    procs = start_nodes(launch, bins)
    fpub = ros.publisher(FaultSet, "fault_set")
    spub = ros.publisher(FlightState, "flight_state")
    cpub = ros.publisher(MotorSpeeds, "motor_command")
    ready(ros, track, allocations, faults_pub=fpub, flight_pub=spub)
    ros.wait_for_match(cpub, 1, 30)
    fpub.publish(FaultSet(failed_motors=[7]))
    spub.publish(FlightState(theta=float("nan")))
    spub.publish(FlightState(theta=math.pi / 2))
    cpub.publish(MotorSpeeds(rpm=[1.0, 2.0]))
    procs[1].wait_for_output(r"rejected fault_set \[7\].*motor 7 does not exist", 15)
    procs[1].wait_for_output(r"rejected flight_state.*finite", 15)
    procs[1].wait_for_output(r"rejected flight_state.*π/2", 15)
    procs[0].wait_for_output(r"ignoring fault_set \[7\]", 15)
    t = track.t()
    wait_sim(ros, track, t + 0.5)
    for p in procs:
        p.assert_alive()
    assert all(m.fault_type == Allocation.NONE and m.flight_state.theta == 0.0
               for m in allocations)
    assert max(abs(s[3] - 3.0) for s in track.samples) < 1e-6
