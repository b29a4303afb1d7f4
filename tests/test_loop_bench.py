"""loop_bench (docs/benchmarks.md): a short run of both configurations
completes and its figures hang together. A smoke test only: speeds are not
asserted here (they come from scripts/bench_loop.sh, never from a test)."""

import json
import math
import os
import subprocess

import pytest

STEPS = 500


def cpu_list(text):
    """The CPUs of a `Cpus_allowed_list` such as `0`, `1-3` or `0,2-3`."""
    cpus = set()
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        cpus.update(range(int(lo), int(hi or lo) + 1))
    return cpus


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
    # CPU placement (default split, loop_bench/src/placement.rs): the plant and
    # the stabilizer on the first CPU we may use, everything else on the others
    place = result["cpu_placement"]
    ours = sorted(os.sched_getaffinity(0))
    allowed = {(config, c["process"]): cpu_list(c["cpus_allowed"])
               for config, r in runs.items() for c in r["cpu"]}
    if len(ours) >= 2:
        assert place == {"kind": "split", "loop_cpus": ours[:1], "other_cpus": ours[1:]}, place
        for (config, process), cpus in allowed.items():
            on_loop = process in ("plant_node", "stabilizer_node", "nodes")
            assert cpus == set(ours[:1] if on_loop else ours[1:]), (config, process, cpus)
    else:
        assert place == {"kind": "free"}, place
        assert all(cpus == set(ours) for cpus in allowed.values()), allowed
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
