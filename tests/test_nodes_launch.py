"""multirotor_launch: the default scenario end to end over DDS (three node
processes), and its reproducibility in lockstep."""

from __future__ import annotations

import json

import pytest

import harness


def run_launcher(launch, bins, tmp_path, name, *args):
    p = launch([bins / "multirotor_launch", "--json", "--log-dir", tmp_path / name, *args],
               name=name)
    rc = p.wait(120)
    out = p.stdout().strip().splitlines()
    assert out, f"no summary:\n{p.tail()}"
    summary = json.loads(out[-1])
    return rc, summary


def test_default_scenario_holds_and_is_reproducible(launch, bins, tmp_path):
    """hexa, motor 1 fails at 0.5 s, 3 s, lockstep: type I, held; a second run
    ends in exactly the same state."""
    rc1, s1 = run_launcher(launch, bins, tmp_path, "run1")
    assert rc1 == 0, s1
    assert s1["fault_type"] == "I"
    assert s1["held"] is True
    assert s1["max_tilt_after_fault"] < 0.05 and s1["max_altitude_error"] < 0.2
    assert s1["final"]["t"] == pytest.approx(3.0, abs=1e-9)
    assert s1["final"]["rpm"][0] == 0.0
    rc2, s2 = run_launcher(launch, bins, tmp_path, "run2")
    assert rc2 == 0, s2
    assert s2["final"] == s1["final"], "two lockstep runs differ"


def test_quad_type_ii_through_the_launcher(launch, bins, tmp_path):
    """Quad, motor 2 fails at 0.5 s. The thesis's model (--no-drag: no drag,
    instantaneous motors) holds the tilt below 0.05 rad while the yaw spins up
    for ever. The physical model (the default) is honest about the fault: motor
    4 takes its 30 ms to spin down while nothing can oppose its roll torque, so
    the quad rolls (≈ 0.5 rad) until the spin's gyroscopic coupling takes the
    tilt back; then it hovers spinning at ψ̇* = −7.933 rad/s. That is not "held"
    by the launcher's 0.05 rad rule (exit code 3)."""
    rc, s = run_launcher(launch, bins, tmp_path, "quad", "--frame", "quad", "--failed", "2",
                         "--duration", "2", "--no-drag")
    assert s["fault_type"] == "II", s
    assert s["max_tilt_after_fault"] < 0.05, s
    assert rc == 0, s
    # attitude and altitude only: with position hold (the default) the quad
    # flies back from where the roll took it (1.2 m), tilted up to 0.15 rad
    rc, s = run_launcher(launch, bins, tmp_path, "quad_physical", "--frame", "quad", "--failed", "2",
                         "--duration", "4.5", "--no-position-hold")
    assert s["fault_type"] == "II", s
    assert 0.1 < s["max_tilt_after_fault"] < 0.8, s
    f = s["final"]
    assert max(abs(f["theta"]), abs(f["phi"])) < 0.01, s
    assert f["psi_dot"] == pytest.approx(-7.933, rel=0.02), s
    assert s["max_altitude_error"] < 0.3, s
    assert rc in (0, 3), s


def test_launcher_refuses_outside_the_namespace(launch, bins, tmp_path):
    p = launch([bins / "multirotor_launch"], name="outside", env={"MULTIROTOR_NETNS": "0"})
    assert p.wait(30) == 2
    assert "scripts/netns" in p.stderr()
