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
                 "/stabilizer/status", "/clock", "/tf", "/pose", "/markers",
                 "/robot_description", "/tf_static"}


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


def test_foxglove_live_layout_steers_through_the_bridge():
    """bags/foxglove_live.json (docs/foxglove.md): the 3D panel shows the
    markers and tf and its pose tool publishes /goal_pose (Foxglove's default
    is /move_base_simple/goal, which nothing reads); plots of /state; publish
    panels send /fault_set and /goal_pose messages the bridge decodes (only
    fields of the types); the land button calls /land."""
    data = json.loads((ROOT / "bags/foxglove_live.json").read_text())
    panels = data["configById"]
    three_d = [c for pid, c in panels.items() if pid.startswith("3D!")]
    assert len(three_d) == 1
    v = three_d[0]
    assert v["publish"]["type"] == "pose" and v["publish"]["poseTopic"] == "/goal_pose", v["publish"]
    # the pose tool stamps its goal with the display frame (followTf), and
    # the stabilizer takes goals in frame world only
    assert v["followTf"] == "world", v["followTf"]
    assert v["topics"]["/markers"]["visible"] and v["topics"]["/tf"]["visible"]
    plotted = {p["value"] for pid, c in panels.items() if pid.startswith("Plot!") for p in c["paths"]}
    assert {"/state.psi", "/state.position.z", "/state.rpm[0]"} <= plotted, plotted
    fields = {"/fault_set": ({"failed_motors"}, "multirotor_msgs/msg/FaultSet"),
              "/goal_pose": ({"header", "pose"}, "geometry_msgs/msg/PoseStamped")}
    published = {}
    for pid, c in panels.items():
        if pid.startswith("Publish!"):
            keys, datatype = fields[c["topicName"]]
            value = json.loads(c["value"])
            assert set(value) <= keys and c["datatype"] == datatype, (pid, value)
            published.setdefault(c["topicName"], []).append(value)
    assert any(v["failed_motors"] for v in published["/fault_set"]), published
    assert [] in [v["failed_motors"] for v in published["/fault_set"]]
    assert "/goal_pose" in published
    assert any(c.get("serviceName") == "/land" for pid, c in panels.items() if pid.startswith("CallService!"))


# ---------------------------------------------------------------- the layouts

def _is_plain_object(v) -> bool:
    return isinstance(v, dict)


def lichtblick_layout_errors(data) -> list[str]:
    """Lichtblick's check of an imported layout file, rule for rule:
    `validateLayoutData` in packages/suite-base/src/util/layout.ts (Lichtblick
    1.28.1, commit 66adecb99), which useLayoutTransfer.tsx runs on *Import
    from file*; what it throws is shown as "<file> is not a valid layout:
    <message>"."""
    if not _is_plain_object(data):
        return ["expected an object"]
    errors = []
    missing = [f for f in ("configById", "globalVariables") if not _is_plain_object(data.get(f))]
    pc = data.get("playbackConfig")
    # typeof speed !== "number" (a JSON bool is no number there)
    if not _is_plain_object(pc) or not isinstance(pc.get("speed"), (int, float)) \
            or isinstance(pc.get("speed"), bool):
        missing.append("playbackConfig")
    if len(missing) == 1:
        errors.append(f'missing or invalid "{missing[0]}"')
    elif missing:
        errors.append("missing or invalid fields: " + ", ".join(f'"{f}"' for f in missing))
    if "userNodes" in data and not _is_plain_object(data["userNodes"]):
        errors.append('invalid "userNodes"')
    if data.get("layout") is not None and not isinstance(data["layout"], (str, dict)):
        errors.append('invalid "layout"')
    if data.get("version") is not None and (not isinstance(data["version"], (int, float))
                                            or isinstance(data["version"], bool)):
        errors.append('invalid "version"')
    return errors


def layout_leaves(node) -> list[str]:
    """The panel ids of a mosaic layout tree (a string, or first/second)."""
    if isinstance(node, str):
        return [node]
    if isinstance(node, dict):
        return layout_leaves(node.get("first")) + layout_leaves(node.get("second"))
    return []


def test_lichtblick_validation_as_ported_refuses_what_it_refuses():
    """The port above says what Lichtblick says (the issue's report:
    foxglove_goal.json without playbackConfig was refused)."""
    ok = {"configById": {}, "globalVariables": {}, "playbackConfig": {"speed": 1.0}}
    assert lichtblick_layout_errors(ok) == []
    assert lichtblick_layout_errors({**ok, "playbackConfig": None}) == \
        ['missing or invalid "playbackConfig"']
    no_speed = {"configById": {}, "globalVariables": {}, "playbackConfig": {}}
    assert lichtblick_layout_errors(no_speed) == ['missing or invalid "playbackConfig"']
    assert lichtblick_layout_errors({"playbackConfig": {"speed": 1}}) == \
        ['missing or invalid fields: "configById", "globalVariables"']
    assert lichtblick_layout_errors({**ok, "userNodes": []}) == ['invalid "userNodes"']
    assert lichtblick_layout_errors({**ok, "layout": 3}) == ['invalid "layout"']
    assert lichtblick_layout_errors({**ok, "version": "1"}) == ['invalid "version"']
    assert lichtblick_layout_errors([]) == ["expected an object"]


def shipped_files() -> list[Path]:
    """Every file under bags/ that the repository ships (tracked by git)."""
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "bags"],
                             capture_output=True, text=True, check=True).stdout.split()
        if out:
            return sorted(ROOT / f for f in out)
    except (OSError, subprocess.CalledProcessError):
        pass
    return sorted(p for p in (ROOT / "bags").iterdir()
                  if p.is_file() and not p.name.startswith("main_job"))


def test_every_file_under_bags_is_a_bag_a_layout_or_the_readme():
    files = shipped_files()
    layouts = [f for f in files if f.suffix == ".json"]
    assert len(layouts) >= 2, files
    for f in files:
        assert f.suffix in (".mcap", ".json") or f.name == "README.md", \
            f"{f}: neither a bag (.mcap, tested above) nor a layout (.json, tested below)"
    assert {b.name for b in BAGS} == {f.name for f in files if f.suffix == ".mcap"}


@pytest.mark.parametrize("path", [f for f in shipped_files() if f.suffix == ".json"],
                         ids=lambda p: p.name)
def test_layout_opens_in_foxglove_and_lichtblick(path):
    """Every shipped layout: Lichtblick's import check passes, and every
    panel has its title for both apps (Foxglove reads foxglovePanelTitle,
    Lichtblick lichtblickPanelTitle: PANEL_TITLE_CONFIG_KEY in the same
    layout.ts), the same non-empty one; every panel of the layout tree is
    configured."""
    data = json.loads(path.read_text())
    assert lichtblick_layout_errors(data) == []
    panels = data["configById"]
    assert panels
    for pid, cfg in panels.items():
        fox, licht = cfg.get("foxglovePanelTitle"), cfg.get("lichtblickPanelTitle")
        assert isinstance(fox, str) and fox.strip(), f"{pid}: no foxglovePanelTitle"
        assert licht == fox, f"{pid}: lichtblickPanelTitle {licht!r} != foxglovePanelTitle {fox!r}"
    leaves = layout_leaves(data.get("layout"))
    assert leaves and set(leaves) <= set(panels), set(leaves) - set(panels)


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


# ---------------------------------------------------------------- one time base

def message_stamp(d) -> int | None:
    """The header stamp (ns) of a decoded message: its header's, or its first
    transform's or marker's (TFMessage, MarkerArray); None without one."""
    h = getattr(d, "header", None)
    if h is None:
        for field in ("transforms", "markers"):
            items = getattr(d, field, None)
            if items:
                h = items[0].header
                break
    if h is None:
        return None
    return h.stamp.sec * 10**9 + h.stamp.nanosec


def time_base(path: Path) -> dict:
    """The header stamps of a bag against its log-time range, and per topic
    the largest |log time - header stamp| and |publish time - log time| (ns)."""
    _, _, decoded, _ = read_all(path)
    lo = min(m.log_time for _, m, _ in decoded)
    hi = max(m.log_time for _, m, _ in decoded)
    out = {"messages": len(decoded), "stamped": 0, "inside": 0, "log_range": (lo, hi),
           "log_vs_stamp": {}, "publish_vs_log": {}}
    for topic, m, d in decoded:
        pv = out["publish_vs_log"]
        pv[topic] = max(pv.get(topic, 0), abs(m.publish_time - m.log_time))
        s = message_stamp(d)
        if s is None:
            continue
        out["stamped"] += 1
        out["inside"] += lo <= s <= hi
        lv = out["log_vs_stamp"]
        lv[topic] = max(lv.get(topic, 0), abs(m.log_time - s))
    return out


def assert_one_time_base(path: Path, tb: dict) -> None:
    """The issue-26 figure: at least 99 % of the header stamps within the
    bag's log-time range."""
    assert tb["stamped"] > 0, path
    share = tb["inside"] / tb["stamped"]
    print(f"{path.name}: {tb['inside']} of {tb['stamped']} header stamps ({100 * share:.2f} %) "
          f"within the log-time range {tb['log_range'][0] * 1e-9:.3f}..{tb['log_range'][1] * 1e-9:.3f} s "
          f"({tb['messages']} messages)")
    assert share >= 0.99, (path, tb["inside"], tb["stamped"], tb["log_range"])


@pytest.mark.parametrize("path", BAGS, ids=[b.name for b in BAGS])
def test_example_bag_has_one_time_base(path):
    """Written offline in simulated time: log time = publish time = header
    stamp, on every message (bags/README.md)."""
    tb = time_base(path)
    assert_one_time_base(path, tb)
    assert tb["inside"] == tb["stamped"]
    assert max(tb["log_vs_stamp"].values()) == 0, tb["log_vs_stamp"]
    assert max(tb["publish_vs_log"].values()) == 0, tb["publish_vs_log"]
    assert tb["log_range"][0] == 0  # simulated time from 0


def topic_rates(path: Path) -> dict[str, float]:
    """Messages per second of simulated time, per topic."""
    with open(path, "rb") as f:
        times: dict[str, list[int]] = {}
        for _, c, m in make_reader(f).iter_messages():
            times.setdefault(c.topic, []).append(m.log_time)
    return {t: (len(v) - 1) / ((v[-1] - v[0]) * 1e-9) for t, v in times.items()
            if len(v) > 2 and v[-1] > v[0]}


README_EXAMPLE_RATES = (("/state", 200), ("/motor_command", 200), ("/clock", 200),
                        ("/tf", 200), ("/pose", 200), ("/markers", 50))
# a live recording of the default nodes: control_period, clock_period, viz_period
README_LIVE_RATES = (("/state", 1000), ("/motor_command", 1000), ("/clock", 100),
                     ("/tf", 50), ("/pose", 50), ("/markers", 50))


def test_example_rates_are_the_readme_s():
    """bags/README.md's rates of the examples (and of a live recording,
    checked in test_lockstep_run_recorded_played_and_rerecorded)."""
    text = " ".join((ROOT / "bags/README.md").read_text().split())
    assert ("`/state`, `/motor_command`, `/clock`, `/tf` (world → base_link) and `/pose` "
            "at 200 Hz; `/markers` at 50 Hz") in text
    assert ("`/state` and `/motor_command` at 1 kHz, the plant's `control_period`, `/clock` "
            "at 100 Hz, its `clock_period`, and `/tf`, `/pose`, `/markers` at 50 Hz") in text
    for path in BAGS:
        r = topic_rates(path)
        for topic, hz in README_EXAMPLE_RATES:
            assert abs(r[topic] - hz) < 0.02 * hz, (path.name, topic, r[topic])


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
    # the wall clock throughout (no --use-sim-time): log time = receive
    # time, publish time = the writer's DDS source timestamp (rclpy sets it),
    # a little before; the header stamps (0.010 s here) are the publisher's
    with open(first, "rb") as f:
        msgs = [(c.topic, m) for _, c, m in make_reader(f).iter_messages()]
    st = [m for t, m in msgs if t == "/state"]
    assert st[10].log_time > 1_600_000_000 * 10**9
    for m in st:
        assert 0 <= m.log_time - m.publish_time < 2 * 10**9, (m.log_time, m.publish_time)
    assert "record such a run with --use-sim-time" not in rec.stderr()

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
def test_record_use_sim_time_logs_simulated_time(ros, launch, tmp_path):
    """--use-sim-time: a message stamped with simulated time is logged and
    published at its stamp; one without a header (fault_set) at the
    simulated clock when it arrived (the last /clock, carried on by the
    stamps since); a wall-clock stamp (allocation here) neither moves the
    clock nor becomes the log or publish time. /clock is read but, not asked
    for with --topics, not recorded."""
    from multirotor_msgs.msg import Allocation, FaultSet, MultirotorState
    from rosgraph_msgs.msg import Clock

    bag = bag_binary()
    path = tmp_path / "sim.mcap"
    rec = launch([bag, "record", "--use-sim-time", "-o", path,
                  "--topics", "state", "fault_set", "allocation"], name="record")
    rec.wait_for_output(r"writing .*simulated time", timeout=15, stream="stderr")
    state = ros.publisher(MultirotorState, "state")
    faults = ros.publisher(FaultSet, "fault_set")
    alloc = ros.publisher(Allocation, "allocation")
    clock = ros.publisher(Clock, "/clock")
    for topic in ("state", "fault_set", "allocation", "/clock"):
        ros.wait_for_subscribers(topic, 1, timeout=15)
    ros.spin(0.5)
    t0 = 100 * 10**9  # simulated time starts at 100 s
    n, period = 400, 10**6  # 1 ms of simulated time per state, /clock every 10
    for i in range(n):
        t = t0 + i * period
        if i % 10 == 0:
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(t, 10**9)
            clock.publish(c)
        m = MultirotorState()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 10**9)
        state.publish(m)
        if i == n // 2:
            faults.publish(FaultSet(failed_motors=[2]))
            a = Allocation(frame="quad", failed_motors=[2], fault_type=2)
            a.header.stamp.sec = int(time.time())  # a wall-clock stamp
            alloc.publish(a)
        time.sleep(0.001)
    time.sleep(0.5)
    assert rec.stop() == 0
    assert "reading /clock" in rec.stderr()
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = [(c.topic, m, d) for _, c, m, d in r.iter_decoded_messages()]
    assert {t for t, _, _ in msgs} == {"/state", "/fault_set", "/allocation"}
    states = [(m, d) for t, m, d in msgs if t == "/state"]
    assert len(states) == n
    for m, d in states:
        assert m.log_time == m.publish_time == message_stamp(d)
    [(fm, _)] = [(m, d) for t, m, d in msgs if t == "/fault_set"]
    [(am, ad)] = [(m, d) for t, m, d in msgs if t == "/allocation"]
    half = t0 + (n // 2) * period
    for m in (fm, am):
        assert half <= m.log_time < half + 50 * period, m.log_time
        assert m.publish_time == m.log_time
    assert message_stamp(ad) > 1_600_000_000 * 10**9  # the stamp itself is kept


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
    # one time base (the launcher records with --use-sim-time): the log
    # times are simulated time from 0 like the stamps, which they contain
    tb = time_base(first)
    assert_one_time_base(first, tb)
    assert tb["log_range"][0] < 10**9 and tb["log_range"][1] < 10 * 10**9, tb["log_range"]
    # the rates bags/README.md gives for a live recording (simulated time)
    rates = topic_rates(first)
    for topic, hz in README_LIVE_RATES:
        assert abs(rates[topic] - hz) < 0.05 * hz, (topic, rates[topic])
    # header, publish and log time agree: every stamped message is logged
    # and published at its stamp; the unstamped ones (fault_set,
    # flight_state) at the simulated time they arrived at, within the run
    assert max(tb["log_vs_stamp"].values()) == 0, tb["log_vs_stamp"]
    assert max(tb["publish_vs_log"].values()) == 0, tb["publish_vs_log"]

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
