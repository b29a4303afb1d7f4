"""The 20-second soak of CI: scripts/soak.sh 20 (the 1 kHz loop in real time
with `bag record` on, inside this private network namespace) must lose no
message on the reliable topics, keep every process's resident memory and open
files flat, and keep every process running. The full run is
`scripts/soak.sh` (600 s); docs/reliability.md has its figures."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROCESSES = ["plant_node", "allocator_node", "stabilizer_node", "multirotor_launch", "bag"]


@pytest.mark.slow
def test_soak_20_s(bins, tmp_path):
    if not (bins / "bag").is_file():
        pytest.fail(f"{bins}/bag is not built (cargo build -p multirotor_bag)")
    env = dict(os.environ, SOAK_BIN_DIR=str(bins), SOAK_OUT=str(tmp_path / "soak"))
    r = subprocess.run([str(ROOT / "scripts" / "soak.sh"), "20"], env=env, cwd=ROOT,
                       capture_output=True, text=True, timeout=150)
    assert r.stdout.strip(), f"no output; stderr:\n{r.stderr[-3000:]}"
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    report = f"{r.stdout[-4000:]}\nstderr:\n{r.stderr[-2000:]}"
    assert summary["passed"], report
    assert r.returncode == 0, report
    rec = summary["recorder"]
    assert summary["lost"] == 0 and rec["lost"] == 0, report
    # every reliable topic of the loop was recorded, with no gap
    for topic in ["/state", "/clock", "/motor_command", "/allocation", "/fault_set"]:
        t = rec["topics"][topic]
        assert t["received"] > 0 and t["lost"] == 0, (topic, t)
    assert rec["received"] == rec["written"], report
    assert summary["state_rate_hz"] >= 500, report
    for name in PROCESSES:
        p = summary["processes"][name]
        assert p["samples"] >= 15, (name, p)
        assert p["rss_kb"]["growth"] <= summary["rss_growth_limit_kb"], (name, p)
        assert p["fds"]["end"] <= p["fds"]["start"], (name, p)
    # the fault struck and the loop kept flying
    assert summary["launch"]["error"] is None, report
    # the bag is whole and readable
    info = subprocess.run([str(bins / "bag"), "info", rec["output"]], capture_output=True,
                          text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    assert "/state" in info.stdout
