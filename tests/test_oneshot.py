"""One-shot publishers reach the nodes (docs/transport.md).

20 fresh `ros2 topic pub --once` processes (tests/topic_pub.py: wait for the
topic's first subscriber, publish one message, keep alive, exit),
alternating fault_set and flight_state (tests/oneshot.py says what "applied"
means for each): every one is applied by the nodes.

The publishers keep alive 1 s, not the CLI's 0.1 s. A node that matches a
publisher after its publish gets the sample only when the publishing process
answers it, and an rclpy publisher sometimes answers only about 0.4 s later
(docs/transport.md, "What `-w 1` still rests on"): with 0.1 s about 1 fault
set in 100 is lost, outside our nodes. 1 s is short of the Fast DDS
writer's 3 s periodic HEARTBEAT, which is what a late reader waited for
before the base-0 pre-emptive ACKNACK (third_party/README.md). Before the vendored
RustDDS patch (third_party/README.md) the nodes missed most of them: a DATA
that arrived before discovery had matched the new writer was dropped, and
the writer was gone before its next heartbeat could repair it.

A second test stalls its publishers on purpose, as the real stall does, and
checks that a node says on `/rosout` which fault sets it missed
(ros_common/src/lost.rs, the vendored RustDDS's `SampleLost`).

The nodes run in realtime (the fault set flows through the live loop); the
transient-local late-joiner behaviour is covered by test_node_deaths.py
(a restarted allocator gets the latched fault set and flight state).
"""

from __future__ import annotations

import oneshot

N = 20
KEEP_ALIVE = 1.0  # s


def start_nodes(ros, launch, bins) -> oneshot.Observer:
    """Plant (realtime), allocator and stabilizer for the hexa, and an
    observer that has seen the first allocation."""
    f = ["-p", "frame:=hexa"]
    launch([bins / "plant_node", "--ros-args", *f, "-p", "mode:=realtime"], name="plant_node")
    launch([bins / "allocator_node", "--ros-args", *f], name="allocator_node")
    launch([bins / "stabilizer_node"], name="stabilizer_node")
    obs = oneshot.Observer(ros.node)
    ros.wait_for(obs.ready, 30, what="the first allocation")
    return obs


def test_twenty_one_shot_publishers_are_all_applied(ros, launch, bins, domain_id):
    obs = start_nodes(ros, launch, bins)
    outcomes = oneshot.run(N, obs, ros.spin, keep_alive=KEEP_ALIVE)
    s = oneshot.summary(outcomes)
    report = "\n".join(
        f"{o.index}: {o.topic} {o.value}: "
        + (f"{o.applied_after_s * 1e3:.1f} ms" if o.applied else f"not applied by {o.missed_by}")
        for o in outcomes)
    assert s["published"] == N, report
    assert s["applied"] == N, f"{s['applied']} of {N} applied, lost {s['lost']}:\n{report}"
    # both topics were exercised, with changes the nodes had to make
    assert s["by_topic"]["fault_set"]["applied"] == N // 2
    assert s["by_topic"]["flight_state"]["applied"] == N // 2


# The stall that loses a sample, provoked: each publisher process is stopped
# (SIGSTOP, every DDS thread with it) 30 ms after its publish for 0.4 s, and
# exits when it resumes, its 0.1 s keep-alive over. -w 0: the publish does
# not wait for a match, so a node's readers often match the writer after the
# publish and have its HEARTBEAT, but not yet its DATA, when it stops. A node
# that the writer had announced nothing to before it stopped cannot know it
# missed anything (docs/transport.md): such a miss is not asked to be said.
FREEZE = "0.03,0.4"
MAX_PUBLISHERS = 60
REPORTS_WANTED = 2


def test_a_node_says_when_a_publisher_left_before_its_message_arrived(ros, launch, bins, domain_id):
    """docs/transport.md, "A node says what it missed": the nodes say on
    `/rosout` that they lost fault sets (at least two within 60 stalled
    publishers), and never one they got: each publisher fails another single
    motor, so that every miss shows, and no node says it lost more fault
    sets than it was seen to miss."""
    obs = start_nodes(ros, launch, bins)
    outcomes = oneshot.run(MAX_PUBLISHERS, obs, ros.spin, keep_alive=0.1, freeze=FREEZE,
                           wait={"fault_set": 0}, fault_sets_only=True,
                           until=lambda _: sum(obs.said_lost.values()) >= REPORTS_WANTED)
    ros.spin(0.5)  # the last report, 100 ms after the writer left at most
    missed = {}
    for o in outcomes:
        for node in o.missed_by:
            missed[(f"{node}_node", "fault_set")] = missed.get((f"{node}_node", "fault_set"), 0) + 1
    report = "\n".join(
        f"{o.index}: {o.value}: "
        + (f"{o.applied_after_s * 1e3:.1f} ms" if o.applied else f"not applied by {o.missed_by}")
        for o in outcomes)
    said = dict(obs.said_lost)
    assert sum(said.values()) >= REPORTS_WANTED, (
        f"the nodes said they lost {said} in {len(outcomes)} stalled publishers "
        f"(seen missed: {missed}):\n{report}")
    for key, n in said.items():
        assert n <= missed.get(key, 0), f"{key[0]} said it lost {n} of {key[1]}, missed " \
            f"{missed.get(key, 0)}:\n{report}"
