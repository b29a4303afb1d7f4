"""One-shot publishers as a user runs them, and whether the nodes apply them.

`ros2 topic pub --once` (here tests/topic_pub.py, the same behaviour): a fresh
rclpy process waits for matching subscriptions (`-w N`), publishes one
message, stays `--keep-alive` seconds (the CLI's default 0.1 s) and exits.

`-w`: 1 for both topics, the CLI's default, and the CLI's QoS (reliable,
transient-local, depth 1). `fault_set` has two subscribers (plant and
allocator; three with `bag record`): a volatile writer sends a sample only to
the readers it matched when it published (Fast DDS sends a later one a GAP),
so with a volatile publisher and `-w 1` whichever node matched second would
miss it; a transient-local writer gives its history to a reader matched
later, while it lives (`--keep-alive` 0.1 s), which is what the real
`ros2 topic pub` relies on (docs/transport.md). `--wait-fault-set 2` waits for both.
Used by tests/test_oneshot.py (20 in CI) and scripts/bench_oneshot.sh (50,
with the latency distribution; `--recorder` runs `bag record` beside;
`--keep-alive S` changes the publishers' keep-alive from the CLI's 0.1 s;
`--freeze-publisher AFTER,FOR` stops each publisher process AFTER s after
its publish for FOR s, and the summary compares what each node was seen to
miss with what it said on `/rosout` it lost;
`--discovery N` times N fresh participants until they matched every
endpoint; `ONESHOT_SHOW_MATCHES=1` prints each publisher's matched count at
the publish and as it grows, and when it had imported rclpy and created its
publisher). Opens DDS: inside scripts/netns only.

The publishers alternate between the two topics a user commands the nodes
with, and every message changes what the nodes fly, so that its arrival is
seen:

- `fault_set` (even numbers): motor 1 of the hexa failed when the nodes fly
  it intact, restored when either flies it failed. Applied = both the plant
  said so (its `/rosout` record `fault set {1}` / `fault set {}`, which it
  logs when it takes a fault set) and the `allocation` carries it
  (`failed_motors`: the allocator took it too).
- `flight_state` (odd numbers): θ = 0.02 rad when the allocation flies θ = 0,
  else θ = 0. The allocator takes it and publishes an `allocation` carrying
  it, which the plant flies (its feed-forward). Applied = the first
  `allocation` whose `flight_state.theta` equals the published θ.

The next value is chosen from what the nodes are seen to fly, not from what
was sent before, so that one lost message does not make the next one look
delivered. Latency = the observer's receive time of that `state`/`allocation`
minus the publisher's wall clock just before `publish` (one machine, one
clock); it includes the plant's period (1 ms) and the observer's own hop, so
it is an upper bound of the nodes' own latency.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
TOPIC_PUB = str(HERE / "topic_pub.py")
KEEP_ALIVE = 0.1  # the default --keep-alive of `ros2 topic pub`
THETA = 0.02
# A message not applied this long after its publish counts as lost (the
# publisher is gone by then; nothing can repair it any more).
LOST_AFTER = 5.0


@dataclass
class Outcome:
    index: int
    topic: str
    value: str
    published_at: float | None
    applied_after_s: float | None
    publisher_rc: int | None
    missed_by: list[str]

    @property
    def applied(self) -> bool:
        return self.applied_after_s is not None


class Observer:
    """Watches what the nodes fly, with the wall time each change was seen:
    the fault sets the plant reports taking on `/rosout`, and the
    `allocation`'s failed motors and flight state."""

    PLANT_FAULT_SET = re.compile(r"^t = [-0-9.e]+ s: fault set \{([0-9, ]*)\}")
    # what a node says when a publisher left before its message arrived
    # (ros_common/src/lost.rs)
    LOST = re.compile(r"^lost (\d+) message\(s\) on /(\w+)")

    def __init__(self, node):
        from multirotor_msgs.msg import Allocation
        from rcl_interfaces.msg import Log
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        # (seen at, value); fault values are (1,) or (); the plant starts intact
        self.plant_failed: list[tuple[float, tuple[int, ...]]] = [(0.0, ())]
        self.alloc_failed: list[tuple[float, tuple[int, ...]]] = []
        self.theta: list[tuple[float, float]] = []
        # (node, topic) -> messages it said it lost
        self.said_lost: dict[tuple[str, str], int] = {}
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(Allocation, "allocation", self._on_allocation, latched)
        node.create_subscription(Log, "/rosout", self._on_log,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    @staticmethod
    def _changed(seen: list, value) -> None:
        if not seen or seen[-1][1] != value:
            seen.append((time.time(), value))

    def _on_log(self, m) -> None:
        lost = self.LOST.match(m.msg)
        if lost:
            key = (m.name, lost.group(2))
            self.said_lost[key] = self.said_lost.get(key, 0) + int(lost.group(1))
        if m.name != "plant_node":
            return
        found = self.PLANT_FAULT_SET.match(m.msg)
        if found:
            motors = tuple(int(x) for x in found.group(1).replace(",", " ").split())
            self._changed(self.plant_failed, motors)

    def _on_allocation(self, m) -> None:
        self._changed(self.alloc_failed, tuple(m.failed_motors))
        self._changed(self.theta, float(m.flight_state.theta))

    def ready(self) -> bool:
        return bool(self.alloc_failed and self.theta)

    def any_failed(self) -> bool:
        return bool(self.plant_failed[-1][1] or self.alloc_failed[-1][1])

    @staticmethod
    def _first(seen: list, value, t0: float) -> float | None:
        """When `seen` first shows `value` at or after t0 (t0 itself when it
        already did: a node that flies it already has nothing to change)."""
        before = [v for t, v in seen if t < t0]
        if before and before[-1] == value:
            return t0
        return next((t for t, v in seen if t >= t0 and v == value), None)

    def missed_by(self, topic: str, value, t0: float) -> list[str]:
        """Which nodes have not (yet) applied `value` published at `t0`."""
        if topic == "flight_state":
            return [] if self._first(self.theta, value, t0) is not None else ["allocator"]
        return [name for name, seen in (("plant", self.plant_failed),
                                        ("allocator", self.alloc_failed))
                if self._first(seen, value, t0) is None]

    def applied_at(self, topic: str, value, t0: float) -> float | None:
        """When `value` published at `t0` was first seen applied, or None."""
        if topic == "flight_state":
            return self._first(self.theta, value, t0)
        a = self._first(self.plant_failed, value, t0)
        b = self._first(self.alloc_failed, value, t0)
        return None if a is None or b is None else max(a, b)


# The `-w` of the publishers: 1, the default of `ros2 topic pub --once`. The
# publishers are transient-local (the CLI's default QoS), so a subscriber
# matched after the publish still gets the message while the publisher is
# alive (`fault_set` has two or three: plant, allocator, recorder).
SUBSCRIBERS = {"fault_set": 1, "flight_state": 1}


def publisher_command(topic: str, value, wait: int | None = None,
                      keep_alive: float = KEEP_ALIVE, freeze: str | None = None) -> list[str]:
    if topic == "fault_set":
        type_, yaml = "multirotor_msgs/msg/FaultSet", f"{{failed_motors: {list(value)}}}"
    else:
        type_, yaml = "multirotor_msgs/msg/FlightState", f"{{theta: {value}}}"
    wait = SUBSCRIBERS[topic] if wait is None else wait
    return [sys.executable, TOPIC_PUB, "--once", "-w", str(wait), "--keep-alive", str(keep_alive),
            "--print-publish-time", *(["--freeze-after-publish", freeze] if freeze else []),
            topic, type_, yaml]


def run(n: int, observer: Observer, spin, env=None, log=None,
        wait: dict[str, int] | None = None, keep_alive: float = KEEP_ALIVE,
        freeze: str | None = None, fault_sets_only: bool = False,
        until=None) -> list[Outcome]:
    """`n` one-shot publishers one after the other, alternating fault_set and
    flight_state; `spin(seconds)` runs the observer's callbacks; `wait`
    overrides the `-w` per topic; `freeze` ("AFTER,FOR") stalls each
    publisher after its publish (topic_pub.py --freeze-after-publish).
    `fault_sets_only`: every publisher a fault set, motor 1, 2, ... 6 in turn,
    so that each differs from the last and a node that misses one is seen
    missing it. `until(outcomes)`: stop early when it returns true."""
    wait = {**SUBSCRIBERS, **(wait or {})}
    outcomes = []
    for i in range(n):
        if until is not None and until(outcomes):
            break
        if fault_sets_only:
            topic = "fault_set"
            value = (i % 6 + 1,)
        elif i % 2 == 0:
            topic = "fault_set"
            value = () if observer.any_failed() else (1,)
        else:
            topic = "flight_state"
            value = 0.0 if observer.theta[-1][1] != 0.0 else THETA
        started = time.time()
        proc = subprocess.Popen(publisher_command(topic, value, wait[topic], keep_alive, freeze),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        while proc.poll() is None:
            spin(0.02)
        out, err = proc.communicate()
        if log and os.environ.get("ONESHOT_SHOW_MATCHES"):
            log("    " + " ".join(out.split()))
        m = re.search(r"published_at=([0-9.]+)", out)
        published_at = float(m.group(1)) if m else None
        applied_after = None
        if published_at is not None:
            deadline = time.time() + LOST_AFTER
            while True:
                t = observer.applied_at(topic, value, published_at)
                if t is not None:
                    applied_after = t - published_at
                    break
                if time.time() > deadline:
                    break
                spin(0.02)
        o = Outcome(i, topic, repr(list(value)) if topic == "fault_set" else repr(value),
                    published_at, applied_after, proc.returncode,
                    observer.missed_by(topic, value, published_at) if published_at else [])
        outcomes.append(o)
        if log:
            took = time.time() - started
            what = (f"applied after {applied_after * 1e3:.1f} ms" if o.applied
                    else f"LOST (not applied by {', '.join(o.missed_by)})"
                    if published_at is not None
                    else f"publisher failed (rc {proc.returncode}): {err.strip()[-300:]}")
            log(f"{i + 1:3d}/{n} {topic:12s} {o.value:6s} {what}   ({took:.1f} s)")
    return outcomes


def summary(outcomes: list[Outcome], within_s: float = 0.1) -> dict:
    lat = sorted(o.applied_after_s * 1e3 for o in outcomes if o.applied)

    def pct(p):
        if not lat:
            return None
        return lat[min(len(lat) - 1, int(round(p / 100 * (len(lat) - 1))))]

    return {
        "published": sum(o.published_at is not None for o in outcomes),
        "total": len(outcomes),
        "applied": len(lat),
        "applied_within": sum(o.applied and o.applied_after_s <= within_s for o in outcomes),
        "within_ms": within_s * 1e3,
        "lost": [o.index for o in outcomes if o.published_at is not None and not o.applied],
        "latency_ms": {
            "min": lat[0] if lat else None, "p50": pct(50), "p90": pct(90), "p99": pct(99),
            "max": lat[-1] if lat else None,
            "mean": statistics.fmean(lat) if lat else None,
        },
        "by_topic": {
            t: {"total": sum(o.topic == t for o in outcomes),
                "applied": sum(o.topic == t and o.applied for o in outcomes)}
            for t in ("fault_set", "flight_state")
        },
    }


# --- discovery: a fresh participant matches every endpoint ------------------------------

MATCH_PROBE = str(HERE / "match_probe.py")


def expected_matches(recorder: bool) -> dict[str, int]:
    """What a fresh client beside the nodes matches: its publishers' readers
    (fault_set: plant, allocator; flight_state: allocator; goal_pose:
    stabilizer; disturbance: plant; the recorder reads fault_set,
    flight_state and disturbance too) and its subscriptions' writers."""
    r = 1 if recorder else 0
    return {"fault_set": 2 + r, "flight_state": 1 + r, "goal_pose": 1, "disturbance": 1 + r,
            "state": 1, "allocation": 1, "stabilizer/status": 1}


def discovery(n: int, expect: dict[str, int], timeout: float, env=None, log=None) -> list:
    """`n` fresh participants (tests/match_probe.py) one after the other;
    each one's seconds from its start until every endpoint matched (None:
    not within `timeout`), with its counts."""
    out = []
    args = [a for t, k in expect.items() for a in ("--expect", f"{t}={k}")]
    for i in range(n):
        proc = subprocess.run([sys.executable, MATCH_PROBE, *args, "--timeout", str(timeout)],
                              capture_output=True, text=True, env=env, timeout=timeout + 30)
        try:
            r = json.loads(proc.stdout.strip().splitlines()[-1])
        except (IndexError, json.JSONDecodeError):
            r = {"matched_after_s": None, "counts": {}, "error": proc.stderr[-300:]}
        out.append(r)
        if log:
            m = r["matched_after_s"]
            what = f"matched in {m * 1e3:.0f} ms" if m is not None else f"NOT MATCHED {r['counts']}"
            log(f"{i + 1:3d}/{n} {what}")
    return out


# --- the benchmark (scripts/bench_oneshot.sh) -----------------------------------------


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-n", type=int, default=50, help="one-shot publishers (default 50)")
    p.add_argument("--freeze-publisher", metavar="AFTER,FOR", default=None,
                   help="stop each publisher process AFTER s after its publish for FOR s "
                        "(topic_pub.py --freeze-after-publish): the stall that loses samples")
    p.add_argument("--keep-alive", type=float, default=KEEP_ALIVE,
                   help=f"the publishers' --keep-alive (s, default {KEEP_ALIVE}, the CLI's)")
    p.add_argument("--bins", required=True, help="folder of plant_node, allocator_node, ...")
    p.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "42")))
    p.add_argument("--log-dir", default=None, help="node logs (default: a temporary folder)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--wait-fault-set", type=int, default=SUBSCRIBERS["fault_set"],
                   help="the -w of the fault_set publishers (default 1, as ros2 topic pub --once)")
    p.add_argument("--recorder", action="store_true",
                   help="also run `bag record` beside the nodes (a third fault_set subscriber)")
    p.add_argument("--discovery", type=int, default=0, metavar="N",
                   help="instead of one-shot publishers: N fresh participants "
                        "(tests/match_probe.py), each timed until it matched every endpoint")
    p.add_argument("--match-within", type=float, default=2.0,
                   help="--discovery: the bound the exit status checks (s, default 2)")
    p.add_argument("--node-arg", action="append", default=[], metavar="NODE=ARG",
                   help="one more --ros-args argument for a node, e.g. "
                        "allocator_node=--enable-external-lib-logs (repeatable)")
    args = p.parse_args(argv)
    import tempfile

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="bench_oneshot."))
    log_dir.mkdir(parents=True, exist_ok=True)
    bins = Path(args.bins)
    nodes = []
    for name, extra in (("plant_node", ["-p", "mode:=realtime"]), ("allocator_node", []),
                        ("stabilizer_node", [])):
        frame = ["-p", "frame:=hexa"] if name != "stabilizer_node" else []
        more = [a.split("=", 1)[1] for a in args.node_arg if a.split("=", 1)[0] == name]
        cmd = [str(bins / name), "--ros-args", *frame, *extra, *more]
        nodes.append(subprocess.Popen(cmd, stdout=open(log_dir / f"{name}.log", "wb"),
                                      stderr=subprocess.STDOUT, start_new_session=True))
    if args.recorder:
        cmd = [str(bins / "bag"), "record", "-o", str(log_dir / "bench.mcap")]
        nodes.append(subprocess.Popen(cmd, stdout=open(log_dir / "bag_record.log", "wb"),
                                      stderr=subprocess.STDOUT, start_new_session=True))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain)
    ex = SingleThreadedExecutor(context=ctx)
    node = rclpy.create_node("oneshot_observer", context=ctx)
    ex.add_node(node)

    def spin(s):
        end = time.monotonic() + s
        while (left := end - time.monotonic()) > 0:
            ex.spin_once(timeout_sec=min(left, 0.02))

    try:
        obs = Observer(node)
        deadline = time.monotonic() + 60
        while not obs.ready():
            if time.monotonic() > deadline:
                print("bench_oneshot: the nodes did not come up (no state/allocation in 60 s); "
                      f"logs in {log_dir}", file=sys.stderr)
                return 1
            spin(0.1)
        spin(1.0)
        if args.discovery:
            # the observer's own participant stays, as a user's other tools do
            results = discovery(args.discovery, expected_matches(args.recorder), 20.0,
                                log=lambda s: print(s, file=sys.stderr, flush=True))
            times = sorted(r["matched_after_s"] for r in results
                           if r["matched_after_s"] is not None)
            # what discovery adds to the participant's own start (rclpy's
            # import and init, the endpoints' creation)
            waits = sorted(r["matched_after_s"] - r["created_after_s"] for r in results
                           if r["matched_after_s"] is not None)
            within = sum(t <= args.match_within for t in times)
            pct = (lambda q: times[min(len(times) - 1, int(round(q * (len(times) - 1))))] * 1e3
                   if times else float("nan"))
            print(f"discovery: {len(times)} of {len(results)} participants matched every endpoint "
                  f"({'with' if args.recorder else 'without'} the recorder), {within} within "
                  f"{args.match_within} s; ms p50 {pct(0.5):.0f} p90 {pct(0.9):.0f} "
                  f"max {pct(1.0):.0f}; after its endpoints existed: "
                  f"{sum(w <= 0.05 for w in waits)} matched within 50 ms, the longest wait "
                  f"{(waits[-1] if waits else float('nan')) * 1e3:.0f} ms",
                  file=sys.stderr if args.json else sys.stdout)
            if args.json:
                print(json.dumps({"matched": len(times), "total": len(results), "within": within,
                                  "results": results}, indent=1))
            return 0 if within == len(results) else 1
        outcomes = run(args.n, obs, spin, log=lambda s: print(s, file=sys.stderr, flush=True),
                       wait={"fault_set": args.wait_fault_set}, keep_alive=args.keep_alive,
                       freeze=args.freeze_publisher)
    finally:
        for proc in nodes:
            proc.send_signal(2)
        for proc in nodes:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
        ex.shutdown(timeout_sec=1.0)
        ctx.try_shutdown()
    s = summary(outcomes)
    s["outcomes"] = [asdict(o) for o in outcomes]
    s["said_lost"] = {f"{node} {topic}": n for (node, topic), n in obs.said_lost.items()}
    if args.json:
        print(json.dumps(s, indent=1))
    lat = s["latency_ms"]
    fmt = (lambda v: "-" if v is None else f"{v:.1f}")
    print(f"one-shot publishers (keep-alive {args.keep_alive} s, -w {args.wait_fault_set} for fault_set, "
          f"1 for flight_state): applied {s['applied']} of "
          f"{s['total']} (fault_set {s['by_topic']['fault_set']['applied']}/"
          f"{s['by_topic']['fault_set']['total']}, flight_state "
          f"{s['by_topic']['flight_state']['applied']}/{s['by_topic']['flight_state']['total']}); "
          f"within {s['within_ms']:.0f} ms: {s['applied_within']} of {s['total']}",
          file=sys.stderr if args.json else sys.stdout)
    print(f"latency publish -> applied (ms): min {fmt(lat['min'])} p50 {fmt(lat['p50'])} "
          f"p90 {fmt(lat['p90'])} p99 {fmt(lat['p99'])} max {fmt(lat['max'])}; "
          f"lost: {s['lost'] or 'none'}", file=sys.stderr if args.json else sys.stdout)
    missed = {f"{node}_node {t}": sum(o.topic == t and node in o.missed_by for o in outcomes)
              for node in ("plant", "allocator") for t in ("fault_set", "flight_state")}
    pairs = ", ".join(f"{k} {v}/{s['said_lost'].get(k, 0)}" for k, v in missed.items()
                      if v or s["said_lost"].get(k))
    print(f"missed by the nodes / the nodes said they lost: {pairs or 'none'}",
          file=sys.stderr if args.json else sys.stdout)
    return 0 if s["applied_within"] == s["total"] else 1


if __name__ == "__main__":
    sys.exit(main())
