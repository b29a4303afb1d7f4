"""loop_bench (docs/benchmarks.md): a short run of both configurations
completes and its figures hang together. A smoke test only: speeds are not
asserted here (they come from scripts/bench_loop.sh, never from a test)."""

import json
import math
import subprocess

import pytest

STEPS = 500


def test_short_run_of_both_configurations(bins, domain_id, tmp_path):
    exe = bins / "loop_bench"
    if not exe.is_file():
        pytest.fail(f"{exe} is not built (cargo build -p loop_bench)")
    out = subprocess.run(
        [str(exe), "--steps", str(STEPS), "--warmup", "100", "--domain-base", str(domain_id),
         "--log-dir", str(tmp_path / "logs"), "--json", "--pingpong", "300", "--idle-load", "0"],
        capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-4000:]
    result = json.loads(out.stdout)
    runs = {r["config"]: r for r in result["runs"]}
    # the transport's ceiling: a plain RustDDS ping-pong, and the loop's ratio to it
    pp = result["pingpong"]
    assert pp["round_trips"] == 300 and pp["round_trips_per_s"] > 0, pp
    assert 0 < pp["p50_us"] <= pp["p99_us"] <= pp["max_us"], pp
    assert pp["message_bytes"] > 100, pp  # a state's CDR
    for config in ("separate", "one_process"):
        assert pp["loop_ratio"][config] == pytest.approx(
            runs[config]["steps_per_s"] / pp["round_trips_per_s"]), pp
    assert set(runs) == {"separate", "one_process"}
    for config, r in runs.items():
        # every state of the window seen once and answered by its command
        assert r["steps"] == STEPS, (config, r)
        assert r["steps_without_command"] == 0, (config, r)
        assert math.isfinite(r["steps_per_s"]) and r["steps_per_s"] > 0
        lat, step = r["state_to_command"], r["control_step"]
        assert lat["samples"] == STEPS and step["samples"] == STEPS
        assert 0 < lat["p50_us"] <= lat["p99_us"] <= lat["max_us"]
        # a control step contains the state→command latency and the way back
        assert step["p50_us"] > lat["p50_us"]
        # state and motor_command at every step reach the recorder (and
        # /clock every clock_period: every 10 steps by default)
        rec = r["recorder"]
        assert rec["dropped"] == 0 and rec["sequence_gaps"] == 0, rec
        assert rec["messages_in_window"] >= 2.05 * STEPS, rec
        processes = {c["process"]: c["cores"] for c in r["cpu"]}
        nodes = {"plant_node", "allocator_node", "stabilizer_node"} if config == "separate" else {"nodes"}
        assert nodes | {"bag", "observer"} <= set(processes), processes
        assert all(math.isfinite(v) and v >= 0 for v in processes.values())
        assert r["nodes_cpu_cores"] > 0
    assert set(result["ratio_one_process_over_separate"]) >= {"control steps/s", "state→command p99 (µs)"}
