"""`scripts/main_job.sh --secure` (issue 27 item 4, docs/security.md): a
keystore in a temporary folder, the default lockstep scenario secured and
recorded through the recorder's own enclave; the summary is the unsecured
one's, wall-clock fields aside."""

from __future__ import annotations

import json
import os
import re
import subprocess

from harness import ROOT
from test_security import fly


def test_main_job_secure_prints_the_unsecured_summary_and_records(launch, bins, tmp_path):
    rc, plain = fly(launch, bins, tmp_path, "plain")
    assert rc == 0, plain

    bag = tmp_path / "secure.mcap"
    env = dict(os.environ, MAIN_JOB_BIN_DIR=str(bins), TMPDIR=str(tmp_path))
    env.pop("ROS_SECURITY_ENABLE", None)
    out = subprocess.run(["bash", ROOT / "scripts/main_job.sh", "--secure", "--json",
                          "--record", bag, "--log-dir", tmp_path / "secure_logs"],
                         capture_output=True, text=True, timeout=180, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "secured (SROS2, Enforce)" in out.stderr, out.stderr[-2000:]
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    from test_security import WALL_FIELDS
    secured = {k: v for k, v in summary.items() if k not in WALL_FIELDS}
    assert secured == plain
    # the keystore is gone, the bag has the flight (the recorder matched the
    # loop's topics under /bag_record)
    assert not list(tmp_path.glob("multirotor_keystore.*"))
    info = subprocess.run([bins / "bag", "info", bag], capture_output=True, text=True,
                          timeout=60)
    assert info.returncode == 0, info.stderr
    counts = {m.group(1): int(m.group(2))
              for m in re.finditer(r"Topic: (\S+) \| Type: \S+ \| Count: (\d+)", info.stdout)}
    assert counts.get("/fault_set", 0) >= 1, info.stdout
    assert counts.get("/state", 0) > 100, info.stdout
