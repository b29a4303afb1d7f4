"""A fresh rclpy participant beside the nodes: how long until every endpoint matched.

Creates what a user's client has (publishers of `fault_set`, `flight_state`,
`goal_pose`, `disturbance`; subscriptions of `state`, `allocation`,
`stabilizer/status`) and polls the DDS matched counts
(`get_subscription_count` / `get_publisher_count`, which rmw answers from the
writers' and readers' matched sets) until each reaches what `--expect` says,
then prints one JSON line: `{"matched_after_s": ..., "counts": {...}}`
(`matched_after_s` null when `--timeout` passed first). Run by
tests/discovery.py; opens DDS: inside scripts/netns only.

    python tests/match_probe.py --expect fault_set=2 --expect state=1 --timeout 20
"""

from __future__ import annotations

import argparse
import json
import sys
import time

PUBLISHERS = {
    "fault_set": "multirotor_msgs.msg:FaultSet",
    "flight_state": "multirotor_msgs.msg:FlightState",
    "goal_pose": "geometry_msgs.msg:PoseStamped",
    "disturbance": "geometry_msgs.msg:Wrench",
}
SUBSCRIPTIONS = {
    "state": "multirotor_msgs.msg:MultirotorState",
    "allocation": "multirotor_msgs.msg:Allocation",
    "stabilizer/status": "multirotor_msgs.msg:StabilizerStatus",
}


def _cls(spec: str):
    import importlib

    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--expect", action="append", default=[], metavar="TOPIC=N",
                   help="matched endpoints to wait for on TOPIC (repeatable)")
    p.add_argument("--timeout", type=float, default=20.0)
    args = p.parse_args(argv)
    expect = {}
    for e in args.expect:
        topic, _, n = e.partition("=")
        if topic not in PUBLISHERS and topic not in SUBSCRIPTIONS:
            print(f"match_probe: unknown topic {topic!r}", file=sys.stderr)
            return 2
        expect[topic] = int(n)

    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile

    t0 = time.monotonic()
    rclpy.init()
    try:
        node = rclpy.create_node("match_probe")
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        ends = {}
        for topic, spec in PUBLISHERS.items():
            pub = node.create_publisher(_cls(spec), topic, latched)
            ends[topic] = pub.get_subscription_count
        for topic, spec in SUBSCRIPTIONS.items():
            sub = node.create_subscription(_cls(spec), topic, lambda m: None, 10)
            ends[topic] = sub.get_publisher_count
        created = time.monotonic() - t0
        deadline = time.monotonic() + args.timeout
        matched_after = None
        first = {}  # topic -> seconds from the start until it reached its expectation
        steps = {}  # "topic>=k" -> seconds from the start until k endpoints matched
        while True:
            counts = {t: f() for t, f in ends.items()}
            for t, n in expect.items():
                if t not in first and counts[t] >= n:
                    first[t] = round(time.monotonic() - t0, 4)
                for k in range(1, counts[t] + 1):
                    steps.setdefault(f"{t}>={k}", round(time.monotonic() - t0, 4))
            if all(counts[t] >= n for t, n in expect.items()):
                matched_after = time.monotonic() - t0
                break
            if time.monotonic() > deadline:
                break
            rclpy.spin_once(node, timeout_sec=0.005)
        print(json.dumps({"matched_after_s": matched_after, "created_after_s": created,
                          "counts": counts, "topics_after_s": first,
                          "steps_after_s": steps}), flush=True)
        return 0 if matched_after is not None else 1
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
