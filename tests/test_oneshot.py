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

The nodes run in realtime (the fault set flows through the live loop); the
transient-local late-joiner behaviour is covered by test_node_deaths.py
(a restarted allocator gets the latched fault set and flight state).
"""

from __future__ import annotations

import oneshot

N = 20
KEEP_ALIVE = 1.0  # s


def test_twenty_one_shot_publishers_are_all_applied(ros, launch, bins, domain_id):
    f = ["-p", "frame:=hexa"]
    launch([bins / "plant_node", "--ros-args", *f, "-p", "mode:=realtime"], name="plant_node")
    launch([bins / "allocator_node", "--ros-args", *f], name="allocator_node")
    launch([bins / "stabilizer_node"], name="stabilizer_node")
    obs = oneshot.Observer(ros.node)
    ros.wait_for(obs.ready, 30, what="the first allocation")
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
