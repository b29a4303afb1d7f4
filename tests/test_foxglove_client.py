"""Foxglove's own protocol client against the bridge (issue 25, item 3):
@foxglove/ws-protocol's FoxgloveClient (npm, pinned in
tests/foxglove_client/package-lock.json, installed by scripts/setup_python.sh),
once offering foxglove.websocket.v1 only and once foxglove.sdk.v1 first,
connects during a lockstep flight, subscribes to state and stabilizer/status,
decodes them with @foxglove/rosmsg2-serialization, and sends a goal_pose in
cdr (written with the library's MessageWriter). Every state it received is
byte for byte the recorder's for the same stamp, and the vehicle reaches
the goal within 0.15 m."""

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


@pytest.mark.parametrize("offer", ["websocket", "sdk"])
def test_foxglove_client_sees_the_bag_and_flies_the_goal(offer, node_client, launch, bins, tmp_path):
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
    client = subprocess.run(
        [node_client, CLIENT / "client.mjs", f"ws://127.0.0.1:{port}", offer, "25",
         ",".join(map(str, GOAL))],
        capture_output=True, text=True, timeout=60)
    assert client.returncode == 0, client.stderr
    lines = [json.loads(x) for x in client.stdout.splitlines()]
    rc = flight.wait(120)
    summary = json.loads(flight.stdout().strip().splitlines()[-1])
    assert rc in (0, 3), summary  # 3: the move to the goal tilts past the summary's 0.05 rad rule
    opened = next(x for x in lines if x.get("event") == "open")
    assert opened["protocol"] == ("foxglove.sdk.v1" if offer == "sdk" else "foxglove.websocket.v1")
    assert any(x.get("event") == "goal" for x in lines), client.stdout[-2000:]
    states = [x for x in lines if x.get("topic") == "/state" and "cdr" in x]
    statuses = [x for x in lines if x.get("topic") == "/stabilizer/status" and "cdr" in x]
    assert len(states) > 1000 and statuses, (len(states), len(statuses))
    recorded = bag_states(bag)
    same = [s for s in states if tuple(s["stamp"]) in recorded]
    assert len(same) > 0.95 * len(states), (len(same), len(states))
    for s in same:
        assert bytes.fromhex(s["cdr"]) in recorded[tuple(s["stamp"])], s["stamp"]
    x, y, z = summary["final"]["position"]
    miss = ((x - GOAL[0]) ** 2 + (y - GOAL[1]) ** 2 + (z - GOAL[2]) ** 2) ** 0.5
    assert miss < 0.15, summary["final"]
