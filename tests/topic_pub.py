"""Build ROS 2 messages from YAML, as `ros2 topic pub` does, and publish them.

rosidl_runtime_py (where `ros2 topic pub` gets this from) is not on PyPI, so
this module does the same job for the tests and for hand use:

    >>> from topic_pub import make_message
    >>> make_message("multirotor_msgs/msg/FaultSet", "{failed_motors: [1]}")
    multirotor_msgs.msg.FaultSet(failed_motors=[1])

Semantics (those of rosidl_runtime_py.set_message_fields):
- The YAML is a mapping from field names to values; fields left out keep their
  defaults. An empty string or `{}` gives the default message.
- Nested messages are mappings; arrays of messages are lists of mappings.
- Numbers are converted to the field's type (an int into a float64 field;
  a string such as `1e-3`, which YAML 1.1 does not read as a number, too);
  a float into an integer field, a non-bool into a bool field, or a value out
  of range is an error.
- A `builtin_interfaces/Time` field accepts `now`, and a `std_msgs/Header`
  field accepts `auto` (stamp = now, frame_id empty), as `ros2 topic pub` does.
- Unknown fields raise `MessageFieldError`, naming the field and the fields
  that exist.

As a command (DDS: run it inside scripts/netns only):

    scripts/netns python tests/topic_pub.py --once fault_set \
        multirotor_msgs/msg/FaultSet "{failed_motors: [1]}"
"""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import time
from typing import Any, Callable, Mapping

import yaml

__all__ = [
    "MessageFieldError",
    "get_message_class",
    "make_message",
    "set_message_fields",
    "parse_values",
    "main",
]


class MessageFieldError(ValueError):
    """A YAML value that does not fit the message."""


def get_message_class(type_str: str):
    """The class of `pkg/msg/Name` (also accepted: `pkg/Name`, `pkg.msg.Name`)."""
    parts = type_str.replace(".", "/").split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "msg":
        raise ValueError(f"message type must look like 'pkg/msg/Name', not {type_str!r}")
    pkg, _, name = parts
    try:
        module = importlib.import_module(f"{pkg}.msg")
    except ImportError as e:
        raise ValueError(f"unknown message package {pkg!r} for {type_str!r}: {e}") from e
    try:
        cls = getattr(module, name)
    except AttributeError:
        raise ValueError(f"package {pkg!r} has no message {name!r}") from None
    if not hasattr(cls, "get_fields_and_field_types"):
        raise ValueError(f"{type_str!r} is not a ROS message class")
    return cls


def parse_values(values: str | Mapping | None) -> Mapping:
    """YAML text (or an already parsed mapping) as a mapping of field values."""
    if values is None:
        return {}
    if isinstance(values, str):
        try:
            values = yaml.safe_load(values) if values.strip() else {}
        except yaml.YAMLError as e:
            raise MessageFieldError(f"invalid YAML {values!r}: {e}") from e
        if values is None:
            values = {}
    if not isinstance(values, Mapping):
        raise MessageFieldError(f"message values must be a YAML mapping, got {values!r}")
    return values


def make_message(type_str: str | type, values: str | Mapping | None = None,
                 *, now: Callable[[], Any] | None = None):
    """A new message of `type_str` (or a message class) with `values` set.

    `now` returns a builtin_interfaces/Time for `now` / `auto` stamps
    (default: the wall clock); pass `node.get_clock().now().to_msg` to use
    a node's clock (simulated time).
    """
    cls = get_message_class(type_str) if isinstance(type_str, str) else type_str
    msg = cls()
    set_message_fields(msg, parse_values(values), now=now)
    return msg


def _type_name(msg) -> str:
    mod = type(msg).__module__.split(".")
    return f"{mod[0]}/msg/{type(msg).__name__}"


def _wall_time():
    from builtin_interfaces.msg import Time

    ns = time.time_ns()
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _class_of(namespaced_type):
    module = importlib.import_module(".".join(namespaced_type.namespaces))
    return getattr(module, namespaced_type.name)


def set_message_fields(msg, values: Mapping, *, now: Callable[[], Any] | None = None,
                       _path: str = "") -> None:
    """Set `msg`'s fields from the mapping `values`, recursively."""
    from rosidl_parser import definition as d

    names = list(msg.get_fields_and_field_types().keys())
    slot_types = dict(zip(names, msg.SLOT_TYPES))
    for key, value in values.items():
        where = f"{_path}{key}"
        if key not in slot_types:
            raise MessageFieldError(
                f"{_type_name(msg)} has no field {where!r} (fields: {', '.join(names) or 'none'})")
        slot = slot_types[key]
        try:
            if isinstance(slot, d.AbstractNestedType):
                if not isinstance(value, (list, tuple)):
                    raise MessageFieldError(f"{where}: expected a list, got {value!r}")
                if isinstance(slot, d.Array) and len(value) != slot.size:
                    raise MessageFieldError(
                        f"{where}: expected exactly {slot.size} elements, got {len(value)}")
                if isinstance(slot, d.BoundedSequence) and len(value) > slot.maximum_size:
                    raise MessageFieldError(
                        f"{where}: at most {slot.maximum_size} elements, got {len(value)}")
                converted = [
                    _convert(slot.value_type, v, f"{where}[{i}]", now)
                    for i, v in enumerate(value)
                ]
                setattr(msg, key, converted)
            else:
                setattr(msg, key, _convert(slot, value, where, now))
        except MessageFieldError:
            raise
        except (AssertionError, TypeError, ValueError, OverflowError) as e:
            raise MessageFieldError(f"{where}: cannot set {value!r}: {e}") from e


def _convert(slot, value, where: str, now):
    from rosidl_parser import definition as d

    if isinstance(slot, d.NamespacedType):
        cls = _class_of(slot)
        full = "/".join(slot.namespaces + [slot.name])
        if full == "builtin_interfaces/msg/Time" and value == "now":
            return (now or _wall_time)()
        if full == "std_msgs/msg/Header" and value == "auto":
            return cls(stamp=(now or _wall_time)())
        if isinstance(value, cls):
            return value
        if value is None:
            value = {}
        if not isinstance(value, Mapping):
            raise MessageFieldError(f"{where}: expected a mapping for {full}, got {value!r}")
        sub = cls()
        set_message_fields(sub, value, now=now, _path=f"{where}.")
        return sub
    if isinstance(slot, d.AbstractGenericString):
        if isinstance(value, (dict, list, tuple)) or value is None:
            raise MessageFieldError(f"{where}: expected a string, got {value!r}")
        return value if isinstance(value, str) else str(value)
    if isinstance(slot, d.BasicType):
        t = slot.typename
        if t == d.BOOLEAN_TYPE:
            if not isinstance(value, bool):
                raise MessageFieldError(f"{where}: expected true or false, got {value!r}")
            return value
        if t in d.FLOATING_POINT_TYPES:
            if isinstance(value, str):
                # PyYAML reads 1e-3 (no dot) as a string; float() takes it.
                try:
                    return float(value)
                except ValueError:
                    raise MessageFieldError(f"{where}: expected a number, got {value!r}") from None
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise MessageFieldError(f"{where}: expected a number, got {value!r}")
            return float(value)
        if t in d.INTEGER_TYPES:
            if isinstance(value, bool) or not isinstance(value, int):
                raise MessageFieldError(f"{where}: expected an integer, got {value!r}")
            return value
        if t == d.OCTET_TYPE:
            if isinstance(value, int) and not isinstance(value, bool):
                if not 0 <= value <= 255:
                    raise MessageFieldError(f"{where}: octet out of range: {value}")
                return bytes([value])
            if isinstance(value, bytes) and len(value) == 1:
                return value
            raise MessageFieldError(f"{where}: expected an octet (0..255), got {value!r}")
        if t in d.CHARACTER_TYPES:
            if isinstance(value, str) and len(value) == 1:
                return value
            if isinstance(value, int) and not isinstance(value, bool):
                return chr(value)
            raise MessageFieldError(f"{where}: expected one character, got {value!r}")
    raise MessageFieldError(f"{where}: unsupported field type {slot!r}")


# --- command line ---------------------------------------------------------------

def _qos(args):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=args.qos_depth,
        reliability=ReliabilityPolicy.RELIABLE if args.qos_reliability == "reliable"
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if args.qos_durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="topic_pub.py",
        description="Publish a message built from YAML, like `ros2 topic pub` "
                    "(run inside scripts/netns).")
    p.add_argument("topic")
    p.add_argument("type", help="e.g. multirotor_msgs/msg/FaultSet")
    p.add_argument("values", nargs="?", default="{}", help='YAML mapping, e.g. "{failed_motors: [1]}"')
    g = p.add_mutually_exclusive_group()
    g.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    g.add_argument("-t", "--times", type=int, help="publish this many messages and exit")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="messages per second (default 1)")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None,
                   help="wait for this many subscriptions before publishing "
                        "(default 1 with --once/--times, else 0)")
    p.add_argument("--wait-timeout", type=float, default=30.0,
                   help="give up waiting for subscriptions after this many seconds")
    # the defaults of `ros2 topic pub` (ros2topic's get_pub_qos_profile and
    # --keep-alive): reliable, transient-local, depth 1, 0.1 s
    p.add_argument("--keep-alive", type=float, default=0.1,
                   help="seconds to stay up after the last message (default 0.1, as ros2 topic pub)")
    p.add_argument("--qos-depth", type=int, default=1)
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"], default="reliable")
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"],
                   default="transient_local",
                   help="default transient_local, as ros2 topic pub: a subscriber matched after "
                        "the publish but within --keep-alive still gets the message")
    p.add_argument("-p", "--print", action="store_true", help="print each message published")
    p.add_argument("--print-publish-time", action="store_true",
                   help="print `published_at=UNIX_SECONDS` (taken just before) after each publish "
                        "(for latency measurements: tests/oneshot.py)")
    p.add_argument("--freeze-after-publish", metavar="AFTER,FOR", default=None,
                   help="testing: AFTER seconds after the last publish, stop the whole process "
                        "(SIGSTOP, every DDS thread with it) for FOR seconds, as a publisher that "
                        "stalls does (docs/transport.md); it then finishes its keep-alive and exits")
    args = p.parse_args(argv)
    freeze = None
    if args.freeze_after_publish:
        try:
            after, length = (float(v) for v in args.freeze_after_publish.split(","))
            if after < 0 or length < 0:
                raise ValueError
            freeze = (after, length)
        except ValueError:
            print(f"topic_pub: --freeze-after-publish takes AFTER,FOR in seconds, not "
                  f"{args.freeze_after_publish!r}", file=sys.stderr)
            return 2

    try:
        cls = get_message_class(args.type)
        values = parse_values(args.values)
        make_message(cls, values)  # fail early, before DDS
    except ValueError as e:
        print(f"topic_pub: {e}", file=sys.stderr)
        return 2

    import rclpy

    times = 1 if args.once else args.times
    wait_n = args.wait_matching_subscriptions
    if wait_n is None:
        wait_n = 1 if times else 0
    t_import = time.time()
    rclpy.init()
    try:
        node = rclpy.create_node("topic_pub")
        pub = node.create_publisher(cls, args.topic, _qos(args))
        t_created = time.time()
        deadline = time.monotonic() + args.wait_timeout
        while pub.get_subscription_count() < wait_n:
            if time.monotonic() > deadline:
                print(f"topic_pub: no {wait_n} subscription(s) on {pub.topic_name} "
                      f"after {args.wait_timeout} s", file=sys.stderr)
                return 1
            rclpy.spin_once(node, timeout_sec=0.05)
        sent = 0
        period = 1.0 / args.rate if args.rate > 0 else 0.0
        while times is None or sent < times:
            msg = make_message(cls, values, now=lambda: node.get_clock().now().to_msg())
            t_publish = time.time()
            pub.publish(msg)
            if args.print_publish_time:
                print(f"published_at={t_publish:.6f} matched={pub.get_subscription_count()}",
                      flush=True)
                # where a slow start spent its time: rclpy imported, the
                # publisher created (rclpy.init and the node included)
                print(f"imported_at={t_import:.6f} created_at={t_created:.6f}", flush=True)
            sent += 1
            if args.print:
                print(f"publishing #{sent}: {msg}", flush=True)
            if times is not None and sent >= times:
                if freeze:
                    subprocess.Popen(["sh", "-c", f"sleep {freeze[0]}; kill -STOP {os.getpid()}; "
                                      f"sleep {freeze[1]}; kill -CONT {os.getpid()}"])
                break
            end = time.monotonic() + period
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=max(0.0, min(0.05, end - time.monotonic())))
        # Give a reliable writer time to deliver (and answer NACKs) before leaving.
        end = time.monotonic() + args.keep_alive
        seen = pub.get_subscription_count()
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.005 if args.print_publish_time else 0.05)
            if args.print_publish_time and pub.get_subscription_count() != seen:
                seen = pub.get_subscription_count()
                print(f"matched={seen} at={time.time():.6f}", flush=True)
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
