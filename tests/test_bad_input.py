"""Bad input on the live system: every kind is refused with a reason on the
node's status (the allocation's `message`, `stabilizer/status`, `/rosout`),
nothing any node publishes carries a NaN or an infinity, the nodes stay up
and keep their last good state. One test per kind of bad input.

The plant runs in realtime (1 kHz) so that rclpy can check every message it
receives without falling behind, on a hexa unless the kind needs another
frame. Build the binaries first (see test_nodes_dds.py).
"""

from __future__ import annotations

import math
import re

import pytest

from test_nodes_dds import latest, start_nodes

# -- what every test checks -------------------------------------------------------


def non_finite(msg, path=""):
    """Paths of the NaN/inf float fields of a message (recursively)."""
    bad = []
    for name, kind in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        where = f"{path}.{name}" if path else name
        if kind in ("double", "float"):
            if not math.isfinite(value):
                bad.append(where)
        elif kind.startswith("sequence<double") or kind.startswith("double["):
            bad.extend(f"{where}[{i}]" for i, v in enumerate(value) if not math.isfinite(v))
        elif hasattr(value, "get_fields_and_field_types"):
            bad.extend(non_finite(value, where))
    return bad


def _finite(values):
    return all(map(math.isfinite, values))


def state_is_finite(m):
    return (_finite((m.psi, m.theta, m.phi, m.psi_dot, m.theta_dot, m.phi_dot,
                     m.position.x, m.position.y, m.position.z,
                     m.velocity.x, m.velocity.y, m.velocity.z)) and _finite(m.rpm))


class Watch:
    """Everything the nodes publish that carries numbers, checked for NaN/inf
    as it arrives, and /rosout. The trajectory is read from `state` (1 kHz):
    rclpy takes what it can of it (keep-last), the checks are cheap."""

    def __init__(self, ros):
        from multirotor_msgs.msg import Allocation, MotorSpeeds, MultirotorState, StabilizerStatus
        from rcl_interfaces.msg import Log

        self.ros = ros
        self.bad: list[str] = []
        self.counts = {}
        # our own NaN commands (the motor_command test) are not the nodes'
        self.ignore_commands = False
        self.samples = []  # (t, x, y, z, psi, theta, phi) from state
        self.allocations = self._sub(Allocation, "allocation", non_finite)
        self.statuses = self._sub(StabilizerStatus, "stabilizer/status", non_finite)
        self.states = self._sub(MultirotorState, "state",
                                lambda m: [] if state_is_finite(m) else ["a field"], keep=200,
                                then=self._sample)
        self.commands = self._sub(MotorSpeeds, "motor_command",
                                  lambda m: [] if self.ignore_commands or _finite(m.rpm)
                                  else ["rpm"], keep=200)
        self.rosout = []
        self.rosout_sub = ros.node.create_subscription(Log, "/rosout", self.rosout.append, 100)

    def _sample(self, m):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.samples.append((t, m.position.x, m.position.y, m.position.z, m.psi, m.theta, m.phi))

    def _sub(self, kind, topic, check, keep=None, then=None):
        received = []

        def on(m):
            self.counts[topic] = self.counts.get(topic, 0) + 1
            bad = check(m)
            if bad:
                self.bad.append(f"{topic}: {', '.join(bad)}")
            received.append(m)
            if keep is not None and len(received) > 2 * keep:
                del received[:keep]
            if then is not None:
                then(m)

        self.ros.node.create_subscription(kind, topic, on, 10)
        return received

    def t(self):
        return self.samples[-1][0] if self.samples else -1.0

    def since(self, t0):
        return [s for s in self.samples if s[0] >= t0]

    def wait_sim(self, t, timeout=30.0):
        self.ros.wait_for(lambda: self.t() >= t, timeout, what=f"simulated time {t:.3f} s on state")

    def logged(self, node: str, pattern: str):
        """A /rosout record of `node` matching `pattern`."""
        rx = re.compile(pattern)
        for r in self.rosout:
            if r.name.endswith(node) and rx.search(r.msg):
                return r
        return None

    def wait_logged(self, node: str, pattern: str, timeout=15.0):
        return self.ros.wait_for(lambda: self.logged(node, pattern), timeout,
                                 what=f"/rosout of {node} matching {pattern!r}")

    def wait_allocation(self, pattern: str, since=0, timeout=15.0):
        rx = re.compile(pattern)
        return self.ros.wait_for(
            lambda: latest(self.allocations[since:], lambda a: rx.search(a.message)), timeout,
            what=f"an allocation whose message matches {pattern!r}")

    def wait_rejected(self, input_pattern: str, reason_pattern: str, since=0, timeout=15.0):
        """The allocation (after `since`) whose typed `rejected_input` and
        `rejected_reason` match; it also carries when (`rejected_stamp`)."""
        ri, rr = re.compile(input_pattern), re.compile(reason_pattern)
        a = self.ros.wait_for(
            lambda: latest(self.allocations[since:],
                           lambda a: ri.search(a.rejected_input) and rr.search(a.rejected_reason)),
            timeout,
            what=f"an allocation rejecting {input_pattern!r} because {reason_pattern!r}")
        assert (a.rejected_stamp.sec, a.rejected_stamp.nanosec) != (0, 0), a
        return a

    def wait_status(self, pattern: str, since=0, timeout=15.0):
        rx = re.compile(pattern)
        return self.ros.wait_for(
            lambda: latest(self.statuses[since:], lambda s: rx.search(s.message)), timeout,
            what=f"a stabilizer/status whose message matches {pattern!r}")

    def assert_clean(self, procs):
        """No NaN/inf anywhere, every node alive, the loop still running."""
        assert not self.bad, self.bad[:10]
        for p in procs:
            p.assert_alive()
        self.wait_sim(self.t() + 0.1)
        for topic in ("allocation", "state", "motor_command", "stabilizer/status"):
            assert self.counts.get(topic, 0) > 0, f"nothing received on {topic}"


def start(ros, launch, bins, frame="hexa", **kw):
    w = Watch(ros)
    procs = start_nodes(launch, bins, frame=frame, mode="realtime", **kw)
    ros.wait_for(lambda: w.allocations and w.samples, 30, what="an allocation and the loop running")
    ros.wait_for(lambda: w.statuses and w.commands, 30, what="the stabilizer to command")
    # /rosout is matched like any topic: a record logged before the nodes'
    # /rosout writers matched ours is not seen (the writer keeps only the last
    # one). The match of every node's writer (and our own node's) before
    # any bad input, so that each refusal's log line is heard.
    ros.wait_for_match(w.rosout_sub, len(procs) + 1, 30)
    # the realtime plant holds t = 0 until the first command: let the flight
    # (and the allocator's clock, which stamps its refusals) start
    w.wait_sim(0.05)
    return w, procs


def publisher(ros, kind, topic, n):
    pub = ros.publisher(kind, topic)
    ros.wait_for_match(pub, n, 30)
    return pub


def begin(ros, launch, bins, kind, topic, readers, **kw):
    """The loop running, a publisher of `kind` on `topic` matched by
    `readers` nodes; also the number of allocations so far and the time."""
    w, procs = start(ros, launch, bins, **kw)
    pub = publisher(ros, kind, topic, readers)
    return w, procs, pub, len(w.allocations), w.t()


def hovering(w, t0, tol=1e-3):
    """Altitude within `tol` of 3 m and level after simulated time t0."""
    after = w.since(t0)
    assert after, "no pose after the bad input"
    worst = max(max(abs(s[3] - 3.0), abs(s[5]), abs(s[6])) for s in after)
    assert worst < tol, f"left hover by {worst}"


# -- the kinds -------------------------------------------------------------------


def test_nan_or_inf_flight_state_is_rejected(ros, launch, bins):
    from multirotor_msgs.msg import Allocation, FlightState

    w, procs, pub, n, t0 = begin(ros, launch, bins, FlightState, "flight_state", 1)
    pub.publish(FlightState(theta=float("nan")))
    a = w.wait_rejected(r"^flight_state \{theta: NaN", r"must be a finite number", n)
    assert a.fault_type == Allocation.NONE and a.flight_state.theta == 0.0
    pub.publish(FlightState(c=float("inf")))
    a = w.wait_rejected(r"^flight_state .*c: inf\}$", r"finite", n)
    assert a.flight_state.c == 0.0
    w.wait_logged("allocator_node", r"rejected flight_state .*NaN")
    w.wait_sim(t0 + 0.3)
    w.assert_clean(procs)
    hovering(w, t0)


def test_attitude_at_half_pi_is_rejected(ros, launch, bins):
    from multirotor_msgs.msg import FlightState

    w, procs, pub, n, t0 = begin(ros, launch, bins, FlightState, "flight_state", 1)
    pub.publish(FlightState(theta=math.pi / 2))
    w.wait_rejected(r"^flight_state \{theta: 1\.57", r"π/2", n)
    pub.publish(FlightState(phi=-math.pi / 2))
    w.wait_rejected(r"^flight_state \{theta: 0, phi: -1\.57", r"sideways or down", n)
    # a good one is taken and clears the note
    m = len(w.allocations)
    pub.publish(FlightState(theta=0.05))
    a = ros.wait_for(lambda: latest(w.allocations[m:], lambda a: a.flight_state.theta == 0.05), 15,
                     what="the good flight state taken")
    assert (a.rejected_input, a.rejected_reason) == ("", ""), a
    assert (a.rejected_stamp.sec, a.rejected_stamp.nanosec) == (0, 0), a
    assert a.message == "", a.message
    w.assert_clean(procs)
    assert all(a.flight_state.theta in (0.0, 0.05) and a.flight_state.phi == 0.0
               for a in w.allocations)
    hovering(w, t0, tol=0.06)  # it pitches to 0.05 rad at the end


def test_absurd_flight_states_are_rejected(ros, launch, bins):
    """|c| beyond 100 m/s², and a tilt the motors cannot hold (hexa at θ = 1.4
    rad needs u > u_max): refused, the last good flight state stays."""
    from multirotor_msgs.msg import FlightState

    w, procs, pub, n, t0 = begin(ros, launch, bins, FlightState, "flight_state", 1)
    pub.publish(FlightState(c=150.0))
    w.wait_rejected(r"^flight_state .*c: 150\}$", r"beyond 100 m/s²", n)
    pub.publish(FlightState(theta=1.4))
    a = w.wait_rejected(r"^flight_state \{theta: 1\.4", r"cannot realize it within", n)
    assert a.flight_state.theta == 0.0 and a.flight_state.c == 0.0
    assert max(a.u) <= 1e8
    w.wait_sim(t0 + 0.3)
    w.assert_clean(procs)
    hovering(w, t0)


def refuse_fault_sets(ros, launch, bins, cases):
    """Each (failed motors, why) is refused by the allocator (its allocation
    says why and keeps no failed motor) and the plant (/rosout); every motor
    still turns and the vehicle hovers."""
    from multirotor_msgs.msg import Allocation, FaultSet

    w, procs, pub, n, t0 = begin(ros, launch, bins, FaultSet, "fault_set", 2)
    for failed, why in cases:
        listed = re.escape(str(failed))
        pub.publish(FaultSet(failed_motors=failed))
        a = w.wait_rejected(rf"^fault_set {listed}$", why, n)
        assert a.fault_type == Allocation.NONE and list(a.failed_motors) == []
        w.wait_logged("plant_node", rf"ignoring fault_set {listed}.*{why}")
    w.wait_sim(t0 + 0.3)
    w.assert_clean(procs)
    assert all(min(s.rpm) > 4000 for s in w.states[-50:])
    hovering(w, t0)


def test_unknown_or_repeated_motor_numbers_are_rejected(ros, launch, bins):
    refuse_fault_sets(ros, launch, bins, [
        ([0], "motor 0 does not exist"), ([7], "motor 7 does not exist"),
        ([2, 2], "motor 2 listed more than once")])


def test_more_failures_than_the_thesis_treats_are_a_fact(ros, launch, bins):
    """Hexa {1,2,3,4}: the thesis treats at most 3 failed motors, but a fault
    is a fact: plant and allocator take it (no refusal), the allocation says
    INFEASIBLE and why, the four motors stop, and the vehicle falls onto the
    ground (z = 0), never below it, with its touchdown reported in the state
    and on /rosout (docs/physics.md). (Before, it was refused and the plant
    kept flying on all six motors.)"""
    from multirotor_msgs.msg import Allocation, FaultSet

    w, procs = start(ros, launch, bins)
    pub = publisher(ros, FaultSet, "fault_set", 2)
    n = len(w.allocations)
    pub.publish(FaultSet(failed_motors=[1, 2, 3, 4]))
    a = ros.wait_for(lambda: latest(w.allocations[n:], lambda a: a.fault_type == Allocation.INFEASIBLE),
                     15, what="an INFEASIBLE allocation for {1,2,3,4}")
    assert list(a.failed_motors) == [1, 2, 3, 4]
    assert a.message and not a.rejected_input, a
    ros.wait_for(lambda: latest(w.states, lambda s: list(s.rpm[:4]) == [0.0] * 4), 15,
                 what="motors 1-4 stopped")
    landed = ros.wait_for(lambda: latest(w.states, lambda s: s.on_ground), 30,
                          what="the vehicle on the ground")
    assert landed.position.z == 0.0 and landed.impact_speed > 5.0, landed
    assert min(s[3] for s in w.samples) >= 0.0, "below the ground"
    w.wait_logged("plant_node", r"touchdown on the ground at \d+\.\d+ m/s")
    w.assert_clean(procs)


def test_fault_set_with_nothing_realizable_falls_and_is_reported(ros, launch, bins):
    """Hexa {1,2,3}: a fault is a fact, so the plant takes it and simulates
    the fall; the allocator says INFEASIBLE and why; the stabilizer has no
    operating point and says so; all numbers stay finite. Restoring the
    motors gives a feasible allocation again."""
    from multirotor_msgs.msg import Allocation, FaultSet

    w, procs = start(ros, launch, bins)
    pub = publisher(ros, FaultSet, "fault_set", 2)
    n, ns = len(w.allocations), len(w.statuses)
    t0 = w.t()
    pub.publish(FaultSet(failed_motors=[1, 2, 3]))
    a = ros.wait_for(lambda: latest(w.allocations[n:], lambda a: a.fault_type == Allocation.INFEASIBLE),
                     15, what="an INFEASIBLE allocation")
    assert list(a.failed_motors) == [1, 2, 3]
    assert "no motor inputs within" in a.message
    assert a.condition_number >= 0.0 and math.isfinite(a.condition_number)
    s = w.wait_status(r"no operating point: the allocation is infeasible", ns)
    assert not s.controllable
    # when the plant took the fault (the first state with motors 1-3 stopped)
    stopped = ros.wait_for(lambda: latest(w.states, lambda s: s.rpm[0] == s.rpm[1] == s.rpm[2] == 0.0),
                           15, what="the plant to stop motors 1-3")
    t_fault = min(s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in w.states
                  if s.rpm[0] == s.rpm[1] == s.rpm[2] == 0.0)
    assert stopped and t_fault >= t0
    w.wait_sim(t_fault + 0.5)
    falling = w.since(t_fault + 0.3)
    # it keeps simulating: stamps go on, the vehicle sinks and tumbles
    assert falling and falling[-1][3] < 3.0 - 0.05, falling[-1]
    assert all(s.rpm[0] == s.rpm[1] == s.rpm[2] == 0.0 for s in w.states[-20:])
    w.assert_clean(procs)
    m = len(w.allocations)
    pub.publish(FaultSet(failed_motors=[]))
    ros.wait_for(lambda: latest(w.allocations[m:], lambda a: a.fault_type == Allocation.NONE),
                 15, what="a feasible allocation after restoring the motors")


def test_uncontrollable_operating_point_keeps_the_feed_forward(ros, launch, bins):
    """Quad {1,2}: motors 3 and 4 alone cannot move every state (Theorem 7's
    rank < 8). The stabilizer stays on the last good feed-forward, says why
    and with which rank, and commands finite speeds."""
    from multirotor_msgs.msg import Allocation, FaultSet

    w, procs = start(ros, launch, bins, frame="quad", stabilizer=("-p", "status_period:=0.2"))
    pub = publisher(ros, FaultSet, "fault_set", 2)
    ns = len(w.statuses)
    hover_rpm = list(w.allocations[-1].rpm)
    pub.publish(FaultSet(failed_motors=[1, 2]))
    s = w.wait_status(r"uncontrollable: the remaining motors \[3, 4\] give controllability rank \d < 8", ns)
    assert not s.controllable and 0 < s.controllability_rank < 8
    assert s.active and len(s.gain) == 0
    a = latest(w.allocations, lambda a: list(a.failed_motors) == [1, 2])
    assert a is not None and a.fault_type == Allocation.INFEASIBLE
    assert a.condition_number == 0.0  # no system at all: 0, not infinity
    ros.spin(0.3)
    recent = w.commands[-20:]
    assert recent
    for c in recent:  # the feed-forward of the last good allocation, exactly
        assert all(abs(x - y) < 1e-6 for x, y in zip(c.rpm, hover_rpm)), (list(c.rpm), hover_rpm)
    w.assert_clean(procs)


def test_parameters_of_wrong_type_or_range_are_rejected(ros, launch, bins):
    """Through the parameter services: a string for `poles`, positive poles,
    a negative `status_period`, a read-only `frame`, an unknown `mode` on the
    plant: each refused with a reason, the old value stays."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    w, procs = start(ros, launch, bins)

    # all clients at once, so that their discovery overlaps
    clients = {(node, service): ros.node.create_client(kind, f"/{node}/{service}")
               for node in ("plant_node", "allocator_node", "stabilizer_node")
               for kind, service in ((SetParameters, "set_parameters"),
                                     (GetParameters, "get_parameters"))}
    ros.wait_for(lambda: all(c.service_is_ready() for c in clients.values()), 30,
                 what="the parameter services of the three nodes")

    def client(kind, node, service):
        return clients[(node, service)]

    def call(c, req):
        fut = c.call_async(req)
        ros.wait_for(lambda: fut.done(), 15, what="the service to answer")
        return fut.result()

    def set_param(node, name, value):
        req = SetParameters.Request()
        req.parameters = [Parameter(name=name, value=value)]
        return call(client(SetParameters, node, "set_parameters"), req).results[0]

    def get_param(node, name):
        req = GetParameters.Request()
        req.names = [name]
        return call(client(GetParameters, node, "get_parameters"), req).values[0]

    D, DA, S = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_DOUBLE_ARRAY,
                ParameterType.PARAMETER_STRING)
    cases = [
        ("stabilizer_node", "poles", ParameterValue(type=S, string_value="-20,-10"), r"type|poles"),
        ("stabilizer_node", "poles", ParameterValue(type=DA, double_array_value=[5.0, -10.0]),
         r"poles"),
        ("stabilizer_node", "status_period", ParameterValue(type=D, double_value=-1.0),
         r"status_period.*positive"),
        ("stabilizer_node", "design", ParameterValue(type=S, string_value="magic"),
         r"unknown design"),
        ("allocator_node", "frame", ParameterValue(type=S, string_value="octo"), r"read.only"),
        ("allocator_node", "rate", ParameterValue(type=D, double_value=float("nan")), r"rate"),
        ("plant_node", "mode", ParameterValue(type=S, string_value="fast"), r"read.only"),
        ("plant_node", "viz_period", ParameterValue(type=S, string_value="often"), r"type"),
    ]
    before = {(node, name): get_param(node, name) for node, name, _, _ in cases}
    for node, name, value, why in cases:
        r = set_param(node, name, value)
        assert not r.successful, (node, name)
        assert re.search(why, r.reason, re.I), (node, name, r.reason)
        after = get_param(node, name)
        assert after == before[(node, name)], (node, name, after)
    # the stabilizer still designs with the default poles
    s = latest(w.statuses, lambda s: s.controllable)
    assert sorted(round(p, 6) for p in s.closed_loop_poles_real) == \
        [-20, -20, -10, -10, -4, -4, -2, -2]
    w.assert_clean(procs)


def test_motor_command_of_wrong_length_is_ignored(ros, launch, bins):
    """A 4-entry command to a hexa, and one with a NaN: the plant refuses
    them (/rosout), keeps flying on the stabilizer's commands."""
    from multirotor_msgs.msg import MotorSpeeds

    w, procs = start(ros, launch, bins)
    w.ignore_commands = True
    pub = publisher(ros, MotorSpeeds, "motor_command", 1)
    t0 = w.t()
    pub.publish(MotorSpeeds(rpm=[1000.0] * 4))
    w.wait_logged("plant_node", r"ignoring motor_command: .*length.*6.*4|ignoring motor_command: .*4.*6")
    pub.publish(MotorSpeeds(rpm=[float("nan")] * 6))
    w.wait_logged("plant_node", r"ignoring motor_command: .*finite")
    w.wait_sim(t0 + 0.3)
    w.assert_clean(procs)
    hovering(w, t0)


MALFORMED = {
    # CDR little-endian header, then too few bytes for six float64
    "flight_state": b"\x00\x01\x00\x00" + b"\x01\x02\x03",
    # a sequence length of 2^32 - 1 with nothing behind it
    "fault_set": b"\x00\x01\x00\x00" + b"\xff\xff\xff\xff",
    # a header whose frame_id string claims 1 GB
    "motor_command": b"\x00\x01\x00\x00" + b"\x00" * 8 + b"\x00\x00\x00\x40",
}


def test_malformed_cdr_is_dropped_and_counted(ros, launch, bins):
    """Raw bytes that are not the message: dropped by the subscriptions,
    counted, reported (allocation message, /rosout), nothing else changes."""
    from multirotor_msgs.msg import FaultSet, FlightState, MotorSpeeds

    w, procs = start(ros, launch, bins)
    kinds = {"flight_state": (FlightState, 1), "fault_set": (FaultSet, 2),
             "motor_command": (MotorSpeeds, 1)}
    pubs = {t: publisher(ros, k, t, n) for t, (k, n) in kinds.items()}
    n = len(w.allocations)
    t0 = w.t()
    for topic, raw in MALFORMED.items():
        pubs[topic].publish(raw)
    pubs["flight_state"].publish(MALFORMED["flight_state"])
    w.wait_rejected(r"^malformed messages \(fault_set 1, flight_state 2, clock 0\)$",
                    r"dropped 3 malformed message\(s\) so far", n, timeout=20)
    w.wait_logged("plant_node", r"dropping a malformed message on /motor_command \(1 so far\)")
    w.wait_logged("plant_node", r"dropping a malformed message on /fault_set \(1 so far\)")
    w.wait_logged("allocator_node", r"dropping a malformed message on /flight_state \(2 so far\)")
    # a good message afterwards is taken as usual
    m = len(w.allocations)
    pubs["flight_state"].publish(FlightState(theta=0.02))
    a = ros.wait_for(lambda: latest(w.allocations[m:], lambda a: a.flight_state.theta == 0.02),
                     15, what="the good flight state after the malformed ones")
    assert a.rejected_input == "" and "malformed" not in a.message
    w.assert_clean(procs)
    hovering(w, t0, tol=0.03)
