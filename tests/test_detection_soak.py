"""The 20-second detection soak of CI: scripts/soak_detect.sh 20 (a noisy 1 kHz
realtime hexa hover with `multirotor_launch --detect`, no motor failing, 0.3 N m
torque pulses of 20 ms on `disturbance` every second and a 0.1 rad pitch
manoeuvre, inside this private network namespace) must declare nothing, hold
the vehicle, keep every process running, and apply every pulse. The full run
is `scripts/soak_detect.sh` (600 s); docs/detection.md ("Realtime soak") has
its figures."""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SECONDS = 20


@pytest.mark.slow
def test_no_false_detection_in_20_s_of_pulses_and_a_pitch(bins, tmp_path):
    """Zero declarations on every channel (detected_fault_set, detector/status,
    the detector's log, the launcher's summary); the true state within the
    tilt, attitude and altitude limits and back at the start; every pulse taken
    by the plant for 20 ms of simulated time, and the pulses visible in the
    true body rates (three quarters of them each, half the open-loop change on
    average: one pulse's 20 ms also hold the controller's own change); the
    detector's largest residual reported against its threshold."""
    for b in ("bag", "detector_node"):
        if not (bins / b).is_file():
            pytest.fail(f"{bins}/{b} is not built (cargo build --workspace --bins)")
    env = dict(os.environ, SOAK_BIN_DIR=str(bins), SOAK_OUT=str(tmp_path / "soak"))
    start = time.monotonic()
    r = subprocess.run([str(ROOT / "scripts" / "soak_detect.sh"), str(SECONDS)], env=env,
                       cwd=ROOT, capture_output=True, text=True, timeout=150)
    wall = time.monotonic() - start
    assert r.stdout.strip(), f"no output; stderr:\n{r.stderr[-3000:]}"
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    report = f"{r.stdout[-4000:]}\nstderr:\n{r.stderr[-2000:]}"
    print(f"{r.stdout[-2500:]}\nwall {wall:.1f} s")
    assert summary["passed"], report
    assert r.returncode == 0, report
    # nothing declared
    assert summary["declarations"] == 0, report
    # every pulse published and taken by the plant for 20 ms; the pulses felt
    p = summary["pulses"]
    assert p["planned"] >= SECONDS - 5, report
    assert p["published"] == p["applied"] == p["planned"], report
    assert abs(p["simulated_seconds_min"] - 0.02) < 1.5e-3, report
    assert abs(p["simulated_seconds_max"] - 0.02) < 1.5e-3, report
    lim = summary["limits"]
    assert p["measured"] == p["applied"], report
    assert p["felt"] >= lim["pulse_felt_fraction"] * p["measured"], report
    assert p["share_of_open_loop_mean"] >= lim["pulse_mean_share"], report
    # the manoeuvre was commanded and flown back from
    assert summary["manoeuvre"]["flight_states_recorded"] == [0.1, 0.0], report
    f = summary["flight"]
    assert f["max_tilt"] < lim["tilt"], report
    assert f["max_altitude_error"] < lim["altitude"], report
    assert f["end_distance_m"] < lim["return"], report
    assert f["max_horizontal_m"] > 1.0, "the pitch manoeuvre did not move the vehicle"
    # the detector ran and said how close it came
    d = summary["detector"]
    assert d["status_period"]["successful"], report
    assert d["statuses"] > 0 and d["max_residual_norm"] is not None, report
    assert summary["launch"]["error"] is None, report
