"""The Foxglove bridge (multirotor_foxglove, docs/foxglove.md) during a flight.

The three nodes in realtime and the bridge; a WebSocket client (the
`websockets` package, speaking the Foxglove WebSocket protocol as the app
does) connects once offering only `foxglove.websocket.v1` (the name that
@foxglove/ws-protocol's FoxgloveClient and older Lichtblick offer, which the
Foxglove SDK alone refuses) and once `foxglove.sdk.v1` first. Each time:
serverInfo, the advertised channels (state, allocation, tf, clock, ... with
their ros2msg schemas, cdr), a `state` decoded from its CDR with the
advertised schema (mcap_ros2's decoder, as Foxglove decodes it), the time
from /clock; then a `goal_pose` published through the bridge (json, then
cdr) that the stabilizer's status then holds; malformed messages refused
with a status; `fault_set` through the bridge changes the allocation; the
`land` service answers. A client offering no Foxglove subprotocol gets 400.
"""

from __future__ import annotations

import asyncio
import json
import re
import struct
import time

import pytest

websockets = pytest.importorskip("websockets")
from websockets.asyncio.client import connect  # noqa: E402

from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic  # noqa: E402

import harness  # noqa: F401,E402  (the fixtures' module)
from test_nodes_dds import start_nodes  # noqa: E402

OFFERS = (["foxglove.websocket.v1"], ["foxglove.sdk.v1", "foxglove.websocket.v1"])
WANTED = ("/state", "/allocation", "/tf", "/clock", "/stabilizer/status", "/markers",
          "/fault_set", "/motor_command", "/robot_description", "/tf_static")


class Session:
    """One connection: what the server said, and helpers."""

    def __init__(self, ws):
        self.ws = ws
        self.info = None
        self.channels = {}      # topic -> advertised channel
        self.services = {}      # name -> advertised service
        self.statuses = []
        self.times = []         # server time messages (ns)
        self.data = {}          # subscription id -> [(log_time, payload)]
        self.responses = {}     # call id -> (encoding, payload)
        self.next_sub = 1
        self.decoders = {}
        self.decoded_cache = {}

    async def pump(self, until, timeout, what):
        """Read until `until()` is truthy."""
        deadline = time.monotonic() + timeout
        while not until():
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no {what} within {timeout} s")
            try:
                m = await asyncio.wait_for(self.ws.recv(), left)
            except asyncio.TimeoutError:
                continue
            self.take(m)
        return until()

    def take(self, m):
        if isinstance(m, str):
            j = json.loads(m)
            op = j.get("op")
            if op == "serverInfo":
                self.info = j
            elif op == "advertise":
                for c in j["channels"]:
                    # one channel a topic (the plant's /tf_static is a system topic too)
                    assert c["topic"] not in self.channels or self.channels[c["topic"]]["id"] == c["id"], c
                    self.channels[c["topic"]] = c
            elif op == "advertiseServices":
                for s in j["services"]:
                    self.services[s["name"]] = s
            elif op == "status":
                self.statuses.append(j)
            return
        op = m[0]
        if op == 1:
            sub, log_time = struct.unpack_from("<IQ", m, 1)
            self.data.setdefault(sub, []).append((log_time, bytes(m[13:])))
        elif op == 2:
            self.times.append(struct.unpack_from("<Q", m, 1)[0])
        elif op == 3:
            _service, call, n = struct.unpack_from("<III", m, 1)
            self.responses[call] = (m[13:13 + n].decode(), bytes(m[13 + n:]))

    async def subscribe(self, topic):
        sub = self.next_sub
        self.next_sub += 1
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sub, "channelId": self.channels[topic]["id"]}]}))
        return sub

    def decoder(self, topic):
        c = self.channels[topic]
        return generate_dynamic(c["schemaName"], c["schema"])[c["schemaName"]]

    def decoded(self, sub, topic):
        """The messages of subscription `sub` so far, decoded (each once)."""
        if topic not in self.decoders:
            self.decoders[topic] = self.decoder(topic)
        out = self.decoded_cache.setdefault(sub, [])
        raw = self.data.get(sub, [])
        dec = self.decoders[topic]
        out.extend((t, dec(p)) for t, p in raw[len(out):])
        return out

    async def advertise(self, cid, topic, encoding, schema_name):
        await self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": cid, "topic": topic, "encoding": encoding, "schemaName": schema_name}]}))

    async def publish(self, cid, payload: bytes):
        await self.ws.send(struct.pack("<BI", 1, cid) + payload)


def stamp_ns(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def bridge_port(proc, timeout=20.0):
    return int(proc.wait_for_output(r"multirotor_foxglove: port (\d+)", timeout).group(1))


async def check_offer(port, offer, goal, encoding, session_extra):
    # close_timeout: after a client that advertised a channel closes, the
    # SDK (0.30.3) keeps the TCP connection open until the client gives up
    # (10 s by default), also without the front; 1 s is plenty here
    async with connect(f"ws://127.0.0.1:{port}", subprotocols=offer, max_size=None,
                       open_timeout=10, close_timeout=1) as ws:
        assert ws.subprotocol == offer[0], (ws.subprotocol, offer)
        s = Session(ws)
        await s.pump(lambda: s.info and all(t in s.channels for t in WANTED) and "/land" in s.services,
                     20, "serverInfo with the channels " + ", ".join(WANTED) + " and /land")
        caps = set(s.info["capabilities"])
        assert {"clientPublish", "time", "services"} <= caps, caps
        assert {"cdr", "json"} <= set(s.info["supportedEncodings"]), s.info
        assert s.info["name"] == "multirotor_foxglove"
        for t in WANTED:
            c = s.channels[t]
            assert (c["encoding"], c["schemaEncoding"]) == ("cdr", "ros2msg"), c
        assert s.channels["/state"]["schemaName"] == "multirotor_msgs/msg/MultirotorState"
        assert "\nstd_msgs/Header header\n" in s.channels["/state"]["schema"]
        assert "MSG: builtin_interfaces/Time" in s.channels["/state"]["schema"]
        assert s.channels["/tf"]["schemaName"] == "tf2_msgs/msg/TFMessage"
        assert s.channels["/clock"]["schemaName"] == "rosgraph_msgs/msg/Clock"
        assert s.channels["/robot_description"]["schemaName"] == "std_msgs/msg/String"

        # state: decoded with the advertised schema, logged at its stamp
        state_sub = await s.subscribe("/state")
        status_sub = await s.subscribe("/stabilizer/status")
        alloc_sub = await s.subscribe("/allocation")
        # (the plant repeats its initial state at t = 0 until the first command)
        def flying():
            return [(t, m) for t, m in s.decoded(state_sub, "/state") if not m.waiting_for_command]
        await s.pump(lambda: len(flying()) >= 50 and s.times, 15, "50 states in flight and a time message")
        states = flying()
        t, m = states[-1]
        assert len(m.rpm) == 6 and all(w > 1000 for w in m.rpm), m.rpm
        assert m.position.z > 1.0, m.position
        assert all(t == stamp_ns(m) for t, m in states), "log time is not the state's stamp"
        stamps = [stamp_ns(m) for _, m in states]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps), stamps[:20]
        assert abs(s.times[-1] - stamps[-1]) < 1_000_000_000, (s.times[-1], stamps[-1])
        # the allocation is latched: the last one reaches a late subscriber at once
        await s.pump(lambda: s.data.get(alloc_sub), 5, "the latched allocation")

        # goal_pose through the bridge: the stabilizer holds it
        pose_type = "geometry_msgs/msg/PoseStamped"
        await s.advertise(7, "/goal_pose", encoding, pose_type)
        msg = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "world"},
               "pose": {"position": {"x": goal[0], "y": goal[1], "z": goal[2]},
                        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}
        if encoding == "json":
            payload = json.dumps(msg).encode()
        else:
            schema = ("std_msgs/Header header\ngeometry_msgs/Pose pose\n" + "=" * 80
                      + "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
                      + "=" * 80 + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
                      + "=" * 80 + "\nMSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n"
                      + "=" * 80 + "\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
                      + "=" * 80 + "\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n")
            payload = serialize_dynamic(pose_type, schema)[pose_type](msg)

        def holding():
            return any(abs(st.hold_position.x - goal[0]) < 1e-9
                       and abs(st.hold_position.y - goal[1]) < 1e-9
                       and abs(st.hold_position.z - goal[2]) < 1e-9
                       for _, st in s.decoded(status_sub, "/stabilizer/status"))
        deadline = time.monotonic() + 20
        while not holding():
            assert time.monotonic() < deadline, "the stabilizer never held the goal sent through the bridge"
            await s.publish(7, payload)
            try:
                await s.pump(holding, 1.0, "")
            except AssertionError:
                pass

        # malformed: refused with a status, the bridge goes on
        n = len(s.statuses)
        await s.publish(7, b"{not json" if encoding == "json" else b"\x00\x01\x00\x00\x01")
        await s.advertise(8, "/motor_command", "cdr", "multirotor_msgs/msg/MotorSpeeds")
        await s.pump(lambda: len(s.statuses) >= n + 2, 5, "two refusals")
        texts = [st["message"] for st in s.statuses[n:]]
        assert any("refusing a message on /goal_pose" in t for t in texts), texts
        assert any("refusing its channel" in t and "/motor_command" in t for t in texts), texts
        before = len(s.data[state_sub])
        await s.pump(lambda: len(s.data[state_sub]) > before + 10, 5, "states after the refusals")
        await session_extra(s, alloc_sub)


async def no_extra(s, alloc_sub):
    return None


async def faults_and_land(s, alloc_sub):
    # fault_set through the bridge (json): the allocator's new allocation
    await s.advertise(9, "fault_set", "json", "multirotor_msgs/msg/FaultSet")
    await s.publish(9, json.dumps({"failed_motors": [1]}).encode())
    await s.pump(lambda: any(list(a.failed_motors) == [1]
                             for _, a in s.decoded(alloc_sub, "/allocation")),
                 10, "an allocation for motor 1")
    # land: the stabilizer's service through the protocol's services
    land = s.services["/land"]
    assert land["type"] == "std_srvs/srv/Trigger"
    request = b"\x00\x01\x00\x00\x00"  # CDR of the empty request (one byte)
    await s.ws.send(struct.pack("<BIII", 2, land["id"], 42, 3) + b"cdr" + request)
    await s.pump(lambda: 42 in s.responses, 10, "the answer of land")
    encoding, payload = s.responses[42]
    assert encoding == "cdr"
    success = payload[4]
    text_len = struct.unpack_from("<I", payload, 8)[0]
    text = payload[12:12 + text_len - 1].decode()
    assert success == 1, text


def test_bridge_during_a_flight_with_both_subprotocols(launch, bins):
    exe = bins / "multirotor_foxglove"
    if not exe.exists():
        pytest.fail(f"{exe} is not built (cargo build -p multirotor_foxglove)")
    start_nodes(launch, bins, mode="realtime", stabilizer=["-p", "status_period:=0.2"])
    bridge = launch([exe, "--ros-args", "-p", "port:=0"], name="multirotor_foxglove")
    port = bridge_port(bridge)

    async def main():
        await check_offer(port, OFFERS[0], (1.0, -0.5, 3.0), "json", no_extra)
        await check_offer(port, OFFERS[1], (-1.0, 0.5, 2.5), "cdr", faults_and_land)
        # no Foxglove subprotocol: refused by the SDK (HTTP 400)
        with pytest.raises(websockets.exceptions.InvalidStatus) as e:
            async with connect(f"ws://127.0.0.1:{port}", subprotocols=["chat"], open_timeout=10):
                pass
        assert e.value.response.status_code == 400

    asyncio.run(main())
    bridge.assert_alive()
    out = bridge.output()
    assert "panicked" not in out, out[-2000:]


def free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_launcher_with_the_bridge_through_the_relay_until_interrupted(launch, bins, tmp_path):
    """`multirotor_launch --realtime --foxglove PORT --foxglove-socket S` as
    scripts/main_job.sh --foxglove starts it (here with the debug binaries),
    and scripts/foxglove_relay.py in front of the socket (outside
    scripts/netns there; in the same namespace here, which changes nothing
    for a Unix socket): a client through the relay gets serverInfo and
    states; SIGINT then ends the flight normally (the summary, no error)."""
    import sys

    from harness import ROOT

    sock = tmp_path / "foxglove.sock"
    port, relay_port = free_port(), free_port()
    launcher = launch([bins / "multirotor_launch", "--realtime", "--duration", "1e9",
                       "--foxglove", str(port), "--foxglove-socket", str(sock),
                       "--log-dir", str(tmp_path / "logs")], name="multirotor_launch")
    relay = launch([sys.executable, ROOT / "scripts/foxglove_relay.py",
                    "--listen", f"127.0.0.1:{relay_port}", "--unix", str(sock)], name="relay")
    relay.wait_for_output(r"foxglove_relay: ws://", 10)
    launcher.wait_for_output(r"failing motors", 30)

    async def through_relay():
        async with connect(f"ws://127.0.0.1:{relay_port}", subprotocols=["foxglove.websocket.v1"],
                           open_timeout=10, close_timeout=1) as ws:
            assert ws.subprotocol == "foxglove.websocket.v1"
            s = Session(ws)
            await s.pump(lambda: s.info and "/state" in s.channels, 20, "serverInfo and /state")
            sub = await s.subscribe("/state")
            await s.pump(lambda: len(s.data.get(sub, [])) >= 20, 10, "20 states through the relay")
            t, m = s.decoded(sub, "/state")[-1]
            assert stamp_ns(m) > 500_000_000, "a state after the fault at 0.5 s"

    asyncio.run(through_relay())
    # a normal end: the summary and 0 (held) or 3 (not held: the realtime
    # transient after the fault can pass the summary's 0.05 rad on a loaded
    # machine), not 1 (an error: "stopped early")
    rc = launcher.stop(sigint_timeout=20)
    out = launcher.stdout()
    assert rc in (0, 3), launcher.tail()
    assert "multirotor_foxglove: exit status: 0" in out, out
    assert re.search(r"held +(yes|NO)", out), out
    assert "stopped early" not in launcher.output()
    relay.stop()


def test_secured_bridge_clients_only_watch_unless_the_parameter_says(launch, bins, tmp_path):
    """Under SROS2 (docs/security.md) the bridge joins the secured domain
    under /multirotor_foxglove and forwards the plant's states; its
    WebSocket clients (no certificate) get no clientPublish and no /land,
    unless `secured_client_publish:=true` (then goal_pose and land; never
    fault_set, which the bridge's enclave may not write)."""
    import subprocess

    from test_security import secure_env

    ks = tmp_path / "ks"
    made = subprocess.run([bins / "multirotor_launch", "security", "create-keystore", ks],
                          capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    env = secure_env(ks)
    launch([bins / "plant_node", "--ros-args", "-p", "frame:=hexa", "-p", "mode:=realtime",
            "-p", "wait_for_command:=false"], name="plant_node", env=env)
    exe = bins / "multirotor_foxglove"
    watch = launch([exe, "--ros-args", "-p", "port:=0"], name="bridge_watch", env=env)
    steer = launch([exe, "--ros-args", "-p", "port:=0", "-p", "secured_client_publish:=true"],
                   name="bridge_steer", env=env)

    async def session(port, then):
        async with connect(f"ws://127.0.0.1:{port}", subprotocols=OFFERS[0], max_size=None,
                           open_timeout=10, close_timeout=1) as ws:
            s = Session(ws)
            await s.pump(lambda: s.info and "/state" in s.channels, 30, "serverInfo and /state")
            sub = await s.subscribe("/state")
            await s.pump(lambda: len(s.data.get(sub, [])) >= 5, 30, "5 secured states")
            await then(s)

    async def watch_only(s):
        caps = set(s.info["capabilities"])
        assert "clientPublish" not in caps and "services" not in caps, caps
        assert "/land" not in s.services

    async def may_steer(s):
        await s.pump(lambda: "/land" in s.services, 10, "/land")
        assert {"clientPublish", "services"} <= set(s.info["capabilities"]), s.info
        await s.advertise(7, "/fault_set", "json", "multirotor_msgs/msg/FaultSet")
        await s.publish(7, json.dumps({"failed_motors": [1]}).encode())
        await s.pump(lambda: any("never published under security" in st.get("message", "")
                                 for st in s.statuses), 10, "the fault_set refusal")

    asyncio.run(session(bridge_port(watch, 30), watch_only))
    asyncio.run(session(bridge_port(steer, 30), may_steer))
    for b in (watch, steer):
        b.assert_alive()
        assert "panicked" not in b.output()
    assert "may only watch" in watch.output() and "may publish goal_pose" in steer.output()
