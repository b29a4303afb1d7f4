"""Upset recovery over DDS (issue 15, docs/recovery.md): a burst of random
commands throws the hexa about; after `fault_set []` and a level
`flight_state` it is level again and climbing back within 5 s.

The plant starts at initial_position [0, 0, 1000] so that the ground is out
of reach. The burst is seeded: 60 flight states at 20 Hz with theta, phi
uniform in [-1.6, 1.6] rad, the fault set switching every 0.15 s (every third
message) among random sets of 0 to 3 motors. Then every motor healthy and a
level flight state. Within 5 s of simulated time the thrust axis is within
0.1 rad of vertical and the vehicle climbs back towards its altitude
reference (the altitude when the level flight state took effect; the
stabilizer keeps it), the status says `recovering` while the recovery law
flies and not at the end, and /rosout has the entry and the exit.

Simulated time and attitude come from the `pose` stamps (viz_period 0.01 s).
Build first: cargo build --workspace --bins
"""

from __future__ import annotations

import math
import random

from test_node_deaths import Rosout, latched
from test_nodes_dds import Track, latest, wait_sim

SEED = 15
FRAME = "hexa"


def tilt_of(sample):
    """Tilt of the thrust axis from vertical: acos(cos theta cos phi)."""
    _, _, _, _, _, theta, phi = sample
    return math.acos(max(-1.0, min(1.0, math.cos(theta) * math.cos(phi))))


def burst(seed=SEED, n=60, every=3):
    rng = random.Random(seed)
    out = []
    faults = []
    for k in range(n):
        if k % every == 0:
            size = rng.randint(0, 3)
            faults = sorted(rng.sample(range(1, 7), size))
        out.append((faults, rng.uniform(-1.6, 1.6), rng.uniform(-1.6, 1.6)))
    return out


def test_random_burst_then_level_recovers_within_5_s(ros, launch, bins):
    from multirotor_msgs.msg import Allocation, FaultSet, FlightState, StabilizerStatus

    allocations = ros.subscribe(Allocation, "allocation", latched())
    statuses = ros.subscribe(StabilizerStatus, "stabilizer/status", 100)
    rosout = Rosout(ros, "stabilizer_node")
    track = Track(ros)
    launch([bins / "plant_node", "--ros-args", "-p", f"frame:={FRAME}",
            "-p", "initial_position:=[0.0, 0.0, 1000.0]", "-p", "viz_period:=0.01"],
           name="plant_node")
    launch([bins / "allocator_node", "--ros-args", "-p", f"frame:={FRAME}"], name="allocator_node")
    stab = launch([bins / "stabilizer_node", "--ros-args", "-p", "status_period:=0.2"],
                  name="stabilizer_node")
    faults = ros.publisher(FaultSet, "fault_set", latched())
    flight = ros.publisher(FlightState, "flight_state", latched())
    ros.wait_for(lambda: allocations, 30, what="a first allocation")
    ros.wait_for(lambda: track.samples, 30, what="the loop to run (pose)")
    ros.wait_for_match(faults, 2, 30)  # plant and allocator
    ros.wait_for_match(flight, 1, 30)  # allocator
    z0 = track.samples[-1][3]
    assert abs(z0 - 1000.0) < 1.0, f"the plant did not start at 1000 m: {z0}"

    # the burst, paced at 20 Hz of wall time
    t_burst = track.t()
    last_faults = None
    for faults_k, theta, phi in burst():
        if faults_k != last_faults:
            faults.publish(FaultSet(failed_motors=faults_k))
            last_faults = faults_k
        flight.publish(FlightState(theta=theta, phi=phi))
        ros.spin(0.05)
    faults.publish(FaultSet(failed_motors=[]))
    flight.publish(FlightState())
    t_level = track.t()
    burst_samples = track.since(t_burst, t_level)
    worst = max(tilt_of(s) for s in burst_samples)
    print(f"burst: {len(burst_samples)} poses over {t_level - t_burst:.2f} s of simulated time, "
          f"largest tilt {worst:.2f} rad, altitude {burst_samples[-1][3]:.1f} m at the level command")

    # the allocator answers the level flight state for every motor healthy
    ros.wait_for(lambda: latest(allocations, lambda m: list(m.failed_motors) == []
                                and m.flight_state.theta == 0.0 and m.flight_state.phi == 0.0),
                 15, what="the allocation for {} and a level flight state")
    wait_sim(ros, track, t_level + 5.0, timeout=120)
    after = track.since(t_level, t_level + 5.0)
    assert after, "no pose after the level command"
    level_from = None
    for s in after:
        if tilt_of(s) >= 0.1:
            level_from = None
        elif level_from is None:
            level_from = s[0]
    low = min(after, key=lambda s: s[3])
    end = after[-1]
    tail = track.since(t_level + 4.0, t_level + 5.0)
    print(f"after the level command: level (tilt < 0.1 rad) from t_level + "
          f"{(level_from or math.nan) - t_level:.2f} s; lowest {low[3]:.1f} m at t_level + "
          f"{low[0] - t_level:.2f} s; at t_level + 5 s: {end[3]:.1f} m, tilt {tilt_of(end):.4f} rad")
    assert level_from is not None and tilt_of(end) < 0.1, \
        f"not level within 5 s: tilt {tilt_of(end):.3f} rad at the end"
    # climbing back: not going down over the last second, above the lowest point
    assert end[3] > low[3] or low[0] < tail[0][0], \
        f"not climbing back: lowest {low[3]:.1f} m, end {end[3]:.1f} m"
    assert tail[-1][3] >= tail[0][3] - 0.05, \
        f"still going down over the last second: {tail[0][3]:.2f} → {tail[-1][3]:.2f} m"
    assert end[3] > 600.0, "fell too far: the ground is 1000 m down"

    # the status said recovering while the recovery law flew, and not at the end
    rec = [m for m in statuses if m.recovering]
    assert rec, "the status never said recovering"
    assert all(m.recovery_reason for m in rec), [m.recovery_reason for m in rec][:3]
    print(f"status: recovering, e.g. because {rec[0].recovery_reason}")
    ros.wait_for(lambda: statuses and not statuses[-1].recovering, 10,
                 what="a status that is not recovering")
    # /rosout: entry and exit
    ros.wait_for(lambda: rosout.find(r"upset recovery engaged"), 10, what="the entry on /rosout")
    ros.wait_for(lambda: rosout.find(r"upset recovery done after"), 10, what="the exit on /rosout")
    stab.assert_alive()
