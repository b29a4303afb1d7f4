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
    rc, s = run_launcher(launch, bins, tmp_path, "quad", "--frame", "quad", "--failed", "2",
                         "--duration", "2")
    assert s["fault_type"] == "II", s
    assert s["max_tilt_after_fault"] < 0.05, s
    assert rc == 0, s


def test_launcher_refuses_outside_the_namespace(launch, bins, tmp_path):
    p = launch([bins / "multirotor_launch"], name="outside", env={"MULTIROTOR_NETNS": "0"})
    assert p.wait(30) == 2
    assert "scripts/netns" in p.stderr()
