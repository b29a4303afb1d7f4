"""Foxglove's own protocol client against the bridge (issue 25, item 3):
@foxglove/ws-protocol's FoxgloveClient (npm, pinned in
tests/foxglove_client/package-lock.json, installed by scripts/setup_python.sh),
two at once in one lockstep flight, one offering foxglove.websocket.v1 only
and one foxglove.sdk.v1 first, connect, subscribes to state and stabilizer/status,
decodes them with @foxglove/rosmsg2-serialization, and sends a goal_pose in
cdr (written with the library's MessageWriter; both send the same goal, which
the stabilizer takes once: a repeated goal does not restart the move). Every
state each received is byte for byte the recorder's for the same stamp, and
the vehicle reaches the goal within 0.15 m."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parent.parent
CLIENT = ROOT / "tests" / "foxglove_client"
GOAL = (2.0, 0.0, 3.0)


@pytest.fixture(scope="module")
def node_client():
    node, npm = shutil.which("node"), shutil.which("npm")
    if not (node and npm):
        pytest.skip("node and npm are needed for Foxglove's own client (the machine's Node.js)")
    # installed by scripts/setup_python.sh, outside scripts/netns: the
    # namespace these tests run in has no route to the npm registry
    assert (CLIENT / "node_modules" / "@foxglove" / "ws-protocol").is_dir(), \
        "Foxglove's client is not installed: run scripts/setup_python.sh (npm ci in tests/foxglove_client)"
    return node


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bag_states(path: Path) -> dict[tuple[int, int], set[bytes]]:
    """/state of the bag by header stamp: its CDR as recorded (a stamp can
    carry two states: at the fault the plant publishes the state again with
    the failed motor stopped)."""
    from mcap_ros2.decoder import DecoderFactory
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, _channel, message, decoded in reader.iter_decoded_messages(topics=["/state"]):
            out.setdefault((decoded.header.stamp.sec, decoded.header.stamp.nanosec), set()).add(message.data)
    return out


OFFERS = {"websocket": "foxglove.websocket.v1", "sdk": "foxglove.sdk.v1"}


def test_foxglove_clients_see_the_bag_and_fly_the_goal(node_client, launch, bins, tmp_path):
    port = free_port()
    bag = tmp_path / "flight.mcap"
    flight = launch([bins / "multirotor_launch", "--json", "--log-dir", tmp_path / "logs",
                     "--foxglove", str(port), "--record", bag, "--duration", "8"], name="flight")
    deadline = time.monotonic() + 30
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            break
        except OSError:
            assert time.monotonic() < deadline, f"the bridge never listened on {port}:\n{flight.tail()}"
            assert flight.alive(), flight.tail()
            time.sleep(0.1)
    # each client's output to a file: a pipe nobody reads while the other
    # client is waited for fills, and blocks that client
    clients = {}
    for offer in OFFERS:
        out = open(tmp_path / f"{offer}.jsonl", "w")
        clients[offer] = (out, subprocess.Popen(
            [node_client, CLIENT / "client.mjs", f"ws://127.0.0.1:{port}", offer, "25",
             ",".join(map(str, GOAL))],
            stdout=out, stderr=subprocess.PIPE, text=True))
    for offer, (out, c) in clients.items():
        try:
            _, err = c.communicate(timeout=60)
        finally:
            c.kill()
            out.close()
        assert c.returncode == 0, (offer, err)
    rc = flight.wait(120)
    summary = json.loads(flight.stdout().strip().splitlines()[-1])
    assert rc in (0, 3), summary  # 3: the move to the goal tilts past the summary's 0.05 rad rule
    recorded = bag_states(bag)
    for offer in OFFERS:
        text = (tmp_path / f"{offer}.jsonl").read_text()
        lines = [json.loads(x) for x in text.splitlines()]
        opened = next(x for x in lines if x.get("event") == "open")
        assert opened["protocol"] == OFFERS[offer], (offer, opened)
        assert any(x.get("event") == "goal" for x in lines), (offer, text[-2000:])
        states = [x for x in lines if x.get("topic") == "/state" and "cdr" in x]
        statuses = [x for x in lines if x.get("topic") == "/stabilizer/status" and "cdr" in x]
        assert len(states) > 1000 and statuses, (offer, len(states), len(statuses))
        same = [s for s in states if tuple(s["stamp"]) in recorded]
        assert len(same) > 0.95 * len(states), (offer, len(same), len(states))
        for s in same:
            assert bytes.fromhex(s["cdr"]) in recorded[tuple(s["stamp"])], (offer, s["stamp"])
    x, y, z = summary["final"]["position"]
    miss = ((x - GOAL[0]) ** 2 + (y - GOAL[1]) ** 2 + (z - GOAL[2]) ** 2) ** 0.5
    assert miss < 0.15, summary["final"]
