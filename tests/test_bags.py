"""The bags: every example in bags/ is a rosbag2-style MCAP that Python's mcap
and mcap_ros2 read; `bag record` / `bag play` round-trip over DDS; a
recorder killed with SIGKILL leaves its completed chunks readable and
`bag recover` makes the file whole; `bag plot` writes PNGs.

Needs the `bag` binary (cargo build -p multirotor_bag); the DDS tests run
inside scripts/netns like every other test here.
"""

from __future__ import annotations

import glob
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Message as McapMessage, Channel as McapChannel
from mcap_ros2.decoder import DecoderFactory

import harness

ROOT = Path(__file__).resolve().parent.parent
def _example_bags():
    """The example bags in the repository: tracked by git (a run's own bags,
    like the main job's bags/main_job.mcap, are not examples)."""
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "bags/*.mcap"],
                             capture_output=True, text=True, check=True).stdout.split()
        if out:
            return sorted(ROOT / f for f in out)
    except (OSError, subprocess.CalledProcessError):
        pass
    return sorted(b for b in (ROOT / "bags").glob("*.mcap") if not b.name.startswith("main_job"))


BAGS = _example_bags()
SYSTEM_TOPICS = {"/state", "/allocation", "/motor_command", "/fault_set", "/flight_state",
                 "/stabilizer/status", "/clock", "/tf", "/pose", "/markers"}


def bag_binary() -> Path:
    d, looked = harness.find_binaries(["bag"])
    if d is None:
        pytest.skip(f"no `bag` binary in {looked} (cargo build -p multirotor_bag)")
    return d / "bag"


def reference_hashes() -> dict[str, str]:
    """RIHS01 hashes rosidl wrote into the type description JSON files."""
    out = {}
    files = glob.glob(str(ROOT / "install/share/*/msg/*.json"))
    files += glob.glob(str(ROOT / ".venv/share/*/msg/*.json"))
    for f in files:
        try:
            d = json.load(open(f))
        except (OSError, ValueError):
            continue
        for h in d.get("type_hashes", []):
            out[h["type_name"]] = h["hash_string"]
    return out


def read_all(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        decoded = [(c.topic, m, d) for _, c, m, d in reader.iter_decoded_messages()]
        metadata = list(reader.iter_metadata())
    return header, summary, decoded, metadata


def raw_by_topic(path: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with open(path, "rb") as f:
        for _, c, m in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(c.topic, []).append(bytes(m.data))
    return out


# ---------------------------------------------------------------- the examples

def test_example_bags_exist_and_are_small():
    assert len(BAGS) >= 7, BAGS
    for b in BAGS:
        assert b.stat().st_size < 5 * 1024 * 1024, b


def test_readme_names_every_bag():
    text = (ROOT / "bags/README.md").read_text()
    for b in BAGS:
        assert b.name in text, b.name


def test_foxglove_layout_is_json():
    layout = json.loads((ROOT / "bags/foxglove_layout.json").read_text())
    text = json.dumps(layout)
    for needle in ("/markers", "/allocation", "/state.psi", "base_link"):
        assert needle in text, needle


@pytest.mark.parametrize("path", BAGS, ids=[b.name for b in BAGS])
def test_example_bag_is_rosbag2_mcap(path):
    header, summary, decoded, metadata = read_all(path)
    assert header.profile == "ros2"
    refs = reference_hashes()
    assert summary.statistics.message_count == len(decoded) > 0
    assert summary.chunk_indexes and all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    topics = {c.topic for c in summary.channels.values()}
    assert SYSTEM_TOPICS <= topics, SYSTEM_TOPICS - topics
    for c in summary.channels.values():
        s = summary.schemas[c.schema_id]
        assert s.encoding == "ros2msg"
        assert re.fullmatch(r"[a-z0-9_]+/msg/[A-Za-z0-9]+", s.name), s.name
        assert c.message_encoding == "cdr"
        assert set(c.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        qos = yaml.safe_load(c.metadata["offered_qos_profiles"])
        assert qos and qos[0]["reliability"] == "reliable"
        assert qos[0]["durability"] in ("volatile", "transient_local")
        assert set(qos[0]) == {"history", "depth", "reliability", "durability", "deadline",
                               "lifespan", "liveliness", "liveliness_lease_duration",
                               "avoid_ros_namespace_conventions"}
        assert c.metadata["topic_type_hash"] == refs[s.name], s.name
    for _, m, _ in decoded:
        assert bytes(m.data[:4]) == b"\x00\x01\x00\x00"
    rosbag2 = [md for md in metadata if md.name == "rosbag2"]
    assert len(rosbag2) == 1
    assert rosbag2[0].metadata["ROS_DISTRO"] == "kilted"
    meta = yaml.safe_load(rosbag2[0].metadata["serialized_metadata"])
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == len(decoded)
    assert meta["ros_distro"] == "kilted"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    for c in summary.channels.values():
        assert counts[c.topic] == summary.statistics.channel_message_counts.get(c.id, 0)


def test_example_contents_match_the_thesis():
    """(C): quad motor 2 failed, type II, ω1 = ω3 = 6735.1766 rpm, ψ̈ = −12.3371."""
    _, _, decoded, _ = read_all(ROOT / "bags/ch5_C_quad_motor2_typeII.mcap")
    alloc = [d for t, _, d in decoded if t == "/allocation"]
    assert alloc and list(alloc[0].failed_motors) == [2]
    assert alloc[0].fault_type == 2
    assert abs(alloc[0].rpm[0] - 6735.1766) < 1e-3 and alloc[0].rpm[1] == 0.0
    assert abs(alloc[0].psi_ddot + 12.3371) < 1e-3
    states = [d for t, _, d in decoded if t == "/state"]
    assert len(states) >= 400
    fall = read_all(ROOT / "bags/infeasible_quad_1_2_falls.mcap")[2]
    alloc = [d for t, _, d in fall if t == "/allocation"]
    assert alloc[-1].fault_type == 3  # INFEASIBLE
    z = [d.position.z for t, _, d in fall if t == "/state"]
    assert z[-1] < z[0] - 1.0
    # onto the ground, never through it (docs/physics.md)
    assert min(z) >= 0.0
    last = [d for t, _, d in fall if t == "/state"][-1]
    assert last.on_ground and last.impact_speed > 5.0, last
    # the physical model's quad {2}: the spin settles at ψ̇*
    spin = read_all(ROOT / "bags/quad_motor2_spin_equilibrium.mcap")[2]
    alloc = [d for t, _, d in spin if t == "/allocation"]
    assert abs(alloc[-1].psi_dot_equilibrium + 7.933) < 1e-3
    states = [d for t, _, d in spin if t == "/state"]
    assert abs(states[-1].psi_dot - alloc[-1].psi_dot_equilibrium) < 0.02 * 7.933
    assert max(abs(states[-1].theta), abs(states[-1].phi)) < 1e-3


def test_plot_writes_pngs(tmp_path):
    bag = bag_binary()
    out = tmp_path / "plots"
    subprocess.run([bag, "plot", ROOT / "bags/ch6_hexa_motor1_stabilized.mcap", "-o", out],
                   check=True, capture_output=True, timeout=120)
    for name in ("angles", "rates", "position", "velocity", "motors"):
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png


def test_info_lists_topics():
    bag = bag_binary()
    r = subprocess.run([bag, "info", ROOT / "bags/ch5_b_quad_yaw.mcap"],
                       check=True, capture_output=True, text=True, timeout=60)
    assert "Topic: /state | Type: multirotor_msgs/msg/MultirotorState" in r.stdout
    assert "ROS distro:        kilted" in r.stdout


# ---------------------------------------------------------------- over DDS

def recorded_counts(proc: harness.Process) -> tuple[int, int, int]:
    m = re.search(r"received (\d+), written (\d+), dropped (\d+)", proc.stderr())
    assert m, proc.stderr()
    return int(m[1]), int(m[2]), int(m[3])


def publish_state_stream(ros, n: int, hz: float):
    """A tiny stand-in for the plant: `n` MultirotorState at `hz` with stamps
    i/hz, a fault set and an allocation in between."""
    from multirotor_msgs.msg import MultirotorState, FaultSet, Allocation
    state = ros.publisher(MultirotorState, "state")
    faults = ros.publisher(FaultSet, "fault_set")
    alloc = ros.publisher(Allocation, "allocation")
    ros.wait_for_subscribers("state", 1, timeout=15)
    ros.wait_for_subscribers("fault_set", 1, timeout=15)
    ros.wait_for_subscribers("allocation", 1, timeout=15)
    # our side sees the match; give the recorder's reader time to see the
    # writer too (a reliable keep-last-10 writer at 1 kHz only keeps 10 ms
    # of history for a reader that matches late)
    ros.spin(0.5)
    start = time.monotonic()
    for i in range(n):
        m = MultirotorState()
        m.header.stamp.sec = i // int(hz)
        m.header.stamp.nanosec = int((i % int(hz)) * 1e9 / hz)
        m.header.frame_id = "world"
        m.theta = 0.001 * i
        m.position.z = 3.0
        m.rpm = [4762.4891] * 4
        state.publish(m)
        if i == n // 2:
            faults.publish(FaultSet(failed_motors=[2]))
            a = Allocation(frame="quad", failed_motors=[2], fault_type=2)
            a.header.stamp = m.header.stamp
            alloc.publish(a)
        delay = start + (i + 1) / hz - time.monotonic()
        if delay > 0:
            time.sleep(delay)


@pytest.mark.slow
def test_record_keeps_up_with_1khz_and_play_round_trips(ros, launch, tmp_path, wait_for):
    bag = bag_binary()
    first = tmp_path / "first.mcap"
    rec = launch([bag, "record", "-o", first], name="record1")
    rec.wait_for_output(r"writing", timeout=15, stream="stderr")
    n = 2000
    publish_state_stream(ros, n, 1000.0)
    time.sleep(0.5)
    assert rec.stop() == 0
    received, written, dropped = recorded_counts(rec)
    assert (received, written, dropped) == (n + 2, n + 2, 0), rec.stderr()
    assert "sequence gaps 0, sent before we matched 0" in rec.stderr()
    a = raw_by_topic(first)
    assert len(a["/state"]) == n and len(a["/fault_set"]) == 1 and len(a["/allocation"]) == 1
    # log time = receive time, publish time = header stamp
    with open(first, "rb") as f:
        msgs = [(c.topic, m) for _, c, m in make_reader(f).iter_messages()]
    st = [m for t, m in msgs if t == "/state"]
    assert st[10].publish_time == 10_000_000
    assert st[10].log_time > 1_600_000_000 * 10**9

    # play it back into a second recorder
    second = tmp_path / "second.mcap"
    rec2 = launch([bag, "record", "-o", second], name="record2")
    rec2.wait_for_output(r"writing", timeout=15, stream="stderr")
    play = launch([bag, "play", first, "--wait-for-subscribers"], name="play")
    assert play.wait(timeout=30) == 0, play.stderr()
    time.sleep(0.5)
    assert rec2.stop() == 0
    b = raw_by_topic(second)
    for topic in ("/state", "/fault_set", "/allocation"):
        assert b.get(topic) == a[topic], topic
    # and the timing: 2000 messages at 1 kHz took about 2 s
    with open(second, "rb") as f:
        st2 = [m for _, c, m in make_reader(f).iter_messages() if c.topic == "/state"]
    span = (st2[-1].log_time - st2[0].log_time) * 1e-9
    assert 1.8 < span < 2.6, span


@pytest.mark.slow
def test_sigkill_leaves_completed_chunks_and_recover_fixes_it(ros, launch, tmp_path):
    bag = bag_binary()
    path = tmp_path / "killed.mcap"
    rec = launch([bag, "record", "-o", path, "--flush-interval", "0.2"], name="record")
    rec.wait_for_output(r"writing", timeout=15, stream="stderr")
    n = 600
    publish_state_stream(ros, n, 1000.0)
    time.sleep(0.8)  # several flushes
    os.kill(rec.pid, signal.SIGKILL)
    rec.wait(timeout=10)
    # a streaming reader gets the completed chunks, then hits the cut
    got = 0
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, McapMessage):
                    got += 1
        except Exception:
            pass
    assert got == n + 2, got
    fixed = tmp_path / "fixed.mcap"
    r = subprocess.run([bag, "recover", path, fixed], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    header, summary, decoded, metadata = read_all(fixed)
    assert header.profile == "ros2"
    assert summary.statistics.message_count == n + 2
    assert len([1 for t, _, _ in decoded if t == "/state"]) == n
    assert any(md.name == "rosbag2" for md in metadata)


@pytest.mark.slow
def test_lockstep_run_recorded_played_and_rerecorded(launch, tmp_path):
    """The real system: multirotor_launch flies hexa motor 1 in lockstep and
    records it with `bag record`; `bag play` puts it back onto DDS and a
    second recorder gets the same messages in the same order on every topic."""
    d, looked = harness.find_binaries(tuple(harness.NODE_BINARIES) + ("bag",))
    if d is None:
        pytest.skip(f"the nodes, multirotor_launch and bag are not all built in {looked}")
    first = tmp_path / "lockstep.mcap"
    run = launch([d / "multirotor_launch", "--record", first, "--duration", "1.5",
                  "--log-dir", tmp_path / "launch_logs"], name="launch")
    assert run.wait(timeout=120) == 0, run.tail()
    bag_log = (tmp_path / "launch_logs" / "bag.log").read_text()
    m = re.search(r"received (\d+), written (\d+), dropped (\d+), sequence gaps (\d+)", bag_log)
    assert m and m[1] == m[2] and m[3] == "0" and m[4] == "0", bag_log
    a = raw_by_topic(first)
    assert len(a["/state"]) >= 1500 and a.get("/allocation") and a.get("/motor_command")
    # offered_qos_profiles as rosbag2 writes them from discovery: the
    # publisher's reliability and durability, history unknown
    with open(first, "rb") as f:
        channels = {c.topic: c for c in make_reader(f).get_summary().channels.values()}
    offers = yaml.safe_load(channels["/allocation"].metadata["offered_qos_profiles"])
    assert offers[0]["history"] == "unknown" and offers[0]["depth"] == 0
    assert offers[0]["durability"] == "transient_local" and offers[0]["reliability"] == "reliable"
    state_offers = yaml.safe_load(channels["/state"].metadata["offered_qos_profiles"])
    assert state_offers[0]["durability"] == "volatile"

    second = tmp_path / "replayed.mcap"
    rec = launch([d / "bag", "record", "-o", second], name="record2")
    rec.wait_for_output(r"writing", timeout=15, stream="stderr")
    play = launch([d / "bag", "play", first, "--wait-for-subscribers"], name="play")
    assert play.wait(timeout=60) == 0, play.stderr()
    time.sleep(0.5)
    assert rec.stop() == 0
    b = raw_by_topic(second)
    assert set(b) == set(a)
    for topic, msgs in a.items():
        assert b[topic] == msgs, f"{topic}: {len(b[topic])} vs {len(msgs)}"
