"""Detection over DDS (docs/detection.md): with `multirotor_launch --detect` the
plant publishes what a flight controller measures (noisy estimate and
commanded speeds on `state`, a BMI088-like `imu`), `detector_node` finds the
failed motor from them alone, and the allocator and stabilizer fly on
`detected_fault_set`. The launcher still injects on `fault_set`, which only the
plant obeys."""

from __future__ import annotations

import json

import pytest


def run_launcher(launch, bins, tmp_path, name, *args):
    p = launch([bins / "multirotor_launch", "--json", "--log-dir", tmp_path / name, *args],
               name=name)
    rc = p.wait(120)
    out = p.stdout().strip().splitlines()
    assert out, f"no summary:\n{p.tail()}"
    return rc, json.loads(out[-1])


@pytest.mark.parametrize("frame,motors", [("hexa", 6), ("octo", 8)])
def test_each_single_motor_is_isolated_within_50_ms_and_held(launch, bins, tmp_path, frame,
                                                              motors):
    """Each motor of the hexa and the octo fails at 0.5 s of a hover (lockstep,
    1.5 s): the detector names exactly that motor within 50 ms of simulated
    time after the fault was published, nothing else, and the vehicle holds
    (tilt < 0.1 rad, altitude within 0.2 m)."""
    delays = []
    for m in range(1, motors + 1):
        rc, s = run_launcher(launch, bins, tmp_path, f"{frame}{m}", "--frame", frame,
                             "--failed", str(m), "--detect", "--duration", "1.5")
        d = s["detection"]
        assert d["detected_motors"] == [m], s
        events = d["events"]
        assert [e["motor"] for e in events] == [m] and events[0]["failed"], s
        delay = events[0]["t"] - d["fault_published_t"]
        assert 0.0 < delay <= 0.05, s
        delays.append(delay)
        assert s["held"] is True and s["max_tilt_after_fault"] < 0.1, s
        assert rc == 0, s
    print(f"{frame}: detection delays (ms) {[round(x * 1e3, 1) for x in delays]}")


def test_without_a_failure_nothing_is_detected(launch, bins, tmp_path):
    """Noise alone raises no alarm: a 3 s healthy hover with the detector (the
    fault is due after the end)."""
    rc, s = run_launcher(launch, bins, tmp_path, "healthy", "--frame", "hexa", "--failed", "1",
                         "--fail-at", "100", "--detect", "--duration", "3")
    assert s["detection"]["detected_motors"] == [], s
    assert s["detection"]["events"] == [], s
    assert rc == 0, s


def test_esc_telemetry_reports_a_failed_motor_in_its_first_sample(ros, launch, bins):
    """`esc_telemetry` (plant parameter, off by default): each motor's measured
    speed every control period, what PX4 detects a motor failure from. A
    failed motor reads 0 in the first sample after the plant applied the
    fault (the same stamp at which `state_truth` shows it stopped), while
    `state` (with `sensor_noise`: the commanded speeds) still shows it
    commanded: the telemetry gives in one sample what the detector infers
    from the motion in 8-9 ms (docs/detection.md)."""
    from multirotor_msgs.msg import FaultSet, MotorSpeeds, MultirotorState
    from rclpy.qos import DurabilityPolicy, QoSProfile

    # deep reader histories: 1 kHz of each, nothing dropped while the test waits
    esc = ros.subscribe(MotorSpeeds, "esc_telemetry", 2000)
    states = ros.subscribe(MultirotorState, "state", 2000)
    truth = ros.subscribe(MultirotorState, "state_truth", 2000)
    # the plant alone (no stabilizer): it flies the feed-forward from the start
    plant = launch([bins / "plant_node", "--ros-args", "-p", "frame:=hexa", "-p", "mode:=realtime",
                    "-p", "wait_for_command:=false",
                    "-p", "sensor_noise:=true", "-p", "esc_telemetry:=true"], name="plant_node")
    ros.wait_for(lambda: len(esc) >= 50 and len(states) >= 50, 30,
                 what="esc_telemetry and state from the plant")
    assert all(len(m.rpm) == 6 and min(m.rpm) > 1000 for m in esc), esc[-1]
    faults = ros.publisher(FaultSet, "fault_set",
                           QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    faults.publish(FaultSet(failed_motors=[2]))
    plant.wait_for_output(r"fault set \{2\}", 15)
    def stopped(msgs):
        return sum(1 for m in msgs if m.rpm[1] == 0.0)

    ros.wait_for(lambda: stopped(esc) >= 20 and stopped(truth) >= 20 and len(states) > len(esc) - 5,
                 15, what="20 telemetry and true-state samples after the fault")
    plant.assert_alive()

    def stamp(m):
        return (m.header.stamp.sec, m.header.stamp.nanosec)

    # per stamp, in publication order: the plant publishes `state_truth` and
    # `esc_telemetry` together, and again at the same stamp when a fault set
    # arrives between two periods (the state before and after it)
    esc_by, truth_by = {}, {}
    for m in esc:
        esc_by.setdefault(stamp(m), []).append(list(m.rpm))
    for m in truth:
        truth_by.setdefault(stamp(m), []).append(list(m.rpm))
    first_stopped = min(s for s, rpms in truth_by.items() if rpms[-1][1] == 0.0)
    assert first_stopped in esc_by, "no telemetry sample at the fault's first period"
    # the telemetry is the true speed at every stamp, whatever was commanded
    # (the two readers matched at different instants and are read
    # separately: compare the stamps both have, as often)
    common = [s for s in esc_by if len(truth_by.get(s, [])) == len(esc_by[s])]
    for s in common:
        assert esc_by[s] == [pytest.approx(r) for r in truth_by[s]], s
    assert len(common) >= 50 and first_stopped in common, (len(common), len(esc_by))
    # motor 2 turns until the fault's first period, reads 0 from then on
    assert esc_by[first_stopped][-1][1] == 0.0
    assert all(r[1] == 0.0 for s in esc_by if s > first_stopped for r in esc_by[s])
    assert all(r[1] > 1000 for s in esc_by if s < first_stopped for r in esc_by[s])
    # the flight controller's own view still has motor 2 commanded
    commanded = [m.rpm[1] for m in states if stamp(m) >= first_stopped]
    assert commanded and min(commanded) > 1000, commanded[:5]


@pytest.mark.parametrize("frame,args,motor,kind,value", [
    ("hexa", ["--degraded", "3:0.6"], 3, "degraded", 0.6),
    ("octo", ["--degraded", "5:0.6"], 5, "degraded", 0.6),
    ("hexa", ["--stuck", "2:5130"], 2, "stuck", 5130.0),
])
def test_a_partial_fault_is_declared_with_its_estimate_and_held(ros, launch, bins, tmp_path,
                                                                frame, args, motor, kind, value):
    """A motor that drops to 60 % (or sticks at hover + 20 %, 5,130 rpm) at 2 s
    of a lockstep hover with the detector in the loop (docs/partial_faults.md):
    `detected_fault_set`, read here by rclpy, names it with its estimate
    within 0.05 (the speed within 3 %) within 300 ms of the fault, nothing
    else is declared, the allocator and stabilizer fly on it, and the vehicle
    holds with tilt < 0.1 rad."""
    from multirotor_msgs.msg import FaultSet
    from rclpy.qos import DurabilityPolicy, QoSProfile

    detected = ros.subscribe(FaultSet, "detected_fault_set",
                             QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    p = launch([bins / "multirotor_launch", "--json", "--log-dir", tmp_path / "run",
                "--frame", frame, *args, "--fail-at", "2", "--detect", "--duration", "3.5"],
               name=f"{frame}-{kind}")
    ros.wait_for(lambda: not p.alive(), 120, what="the launcher to end")
    s = json.loads(p.stdout().strip().splitlines()[-1])
    d = s["detection"]
    events = d["events"]
    assert [(e["motor"], e["kind"]) for e in events][:1] == [(motor, kind)], s
    assert all(e["motor"] == motor for e in events), s
    delay = events[0]["t"] - d["fault_published_t"]
    assert 0.0 < delay <= 0.3, s
    assert s["held"] is True and s["max_tilt_after_fault"] < 0.1, s
    ros.wait_for(lambda: any(m.degraded_motors or m.stuck_motors for m in detected), 10,
                 what="a detected_fault_set with the partial fault")
    last = detected[-1]
    assert list(last.failed_motors) == [], last
    if kind == "degraded":
        assert list(last.degraded_motors) == [motor] and not last.stuck_motors, last
        assert abs(last.effectiveness[0] - value) <= 0.05, last
        assert abs(d["effectiveness"][motor - 1] - value) <= 0.05, d
        healthy = [e for j, e in enumerate(d["effectiveness"]) if j != motor - 1]
        assert all(abs(e - 1.0) <= 0.05 for e in healthy), d
    else:
        assert list(last.stuck_motors) == [motor] and not last.degraded_motors, last
        assert abs(last.stuck_rpm[0] - value) <= 0.03 * value, last
    print(f"{frame} {kind} motor {motor}: declared after {delay * 1e3:.0f} ms, "
          f"value {events[0]['value']:.3f}, tilt {s['max_tilt_after_fault']:.3f} rad")
