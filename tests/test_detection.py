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
