"""The two Python halves of scripts/soak_detect.sh (the detection soak).

    python scripts/soak_detect.py drive OUT SECONDS     # DDS: inside scripts/netns only
    python scripts/soak_detect.py judge OUT SECONDS     # offline: reads OUT

`drive` is an rclpy node beside `multirotor_launch --realtime --detect`. It
waits for the stabilizer's first controllable status (the launcher counts its
flight from there too), sets the detector's `status_period` so that
`detector/status` carries nearly every sample's residual, then publishes

- the documented pulses on `disturbance` (geometry_msgs/Wrench, body frame):
  0.3 N m for 20 ms about body E1, E2, E3 in turn, alternating sign
  (+E1, -E2, +E3, -E1, +E2, -E3, ...), one every second from 1 s on — the
  offline unit test `pulses_and_a_pitch` of model/detection/src/detect_flight.rs. The
  plant holds a wrench until the next message unless its
  `disturbance_duration` (default 0) is set; the driver sets it to 0.02 s, so
  that the plant ends each pulse itself after exactly 20 ms of simulated time
  (a zero wrench sent after 20 ms of wall time lands early or late in
  simulated time by the plant's catch-up on a loaded machine); a zero wrench
  100 ms later is a backstop. The plant logs the simulated time of both;
- a pitch manoeuvre on `flight_state` (latched): theta 0.1 rad from a third
  of the run for 3 s, then hover again. The thesis's flight state
  (Table 4.1) with theta 0.1 and c = 0 accelerates the vehicle forward at
  g tan(theta) ≈ 0.98 m/s²; position hold is off meanwhile (it needs a hover
  operating point) and flies the vehicle back to where it held afterwards.

It listens to `detected_fault_set` (latched) and writes what it did to
OUT/driver.json when the run is over or on SIGINT/SIGTERM.

`judge` reads OUT (the bag, the nodes' logs, the launcher's JSON, the
driver's JSON, the process samples), prints a table and the summary as JSON
on the last line, and exits 0 when every check passes, 1 otherwise. The checks
and their limits are in the docstring of `judge`.
"""

from __future__ import annotations

import bisect
import csv
import json
import math
import os
import re
import signal
import sys
import time
from pathlib import Path

# --- the pulses and the manoeuvre (docs/detection.md, "Realtime soak") --------

PULSE_TORQUE = 0.3      # N m
PULSE_SECONDS = 0.02    # s
PULSE_EVERY = 1.0       # s, the first at 1 s
ZERO_AFTER = 0.1        # s of wall time: a zero wrench after each pulse
PITCH = 0.1             # rad, commanded from a third of the run ...
PITCH_SECONDS = 3.0     # ... for this long, then hover again
# the detector's status period during the soak (wall s): about one status per
# 1 kHz sample, so that the largest residual is seen (default 0.05)
STATUS_PERIOD = float(os.environ.get("SOAK_STATUS_PERIOD", "0.001"))

# --- the limits the judge applies ----------------------------------------------

# largest tilt max(|theta|, |phi|) of the true state at any time (rad): the
# pitch command is 0.1, and position hold flies back from the manoeuvre (3 s
# at 0.1 rad: about 3 m/s to brake) with at most its tilt limit, which with
# the disturbance observer follows the operating point's margin up to
# 0.45 rad (docs/disturbance.md; 0.31-0.32 rad measured, 0.15 before);
# upset recovery engages at 0.6
TILT_LIMIT = float(os.environ.get("SOAK_TILT_LIMIT", "0.5"))
# largest |phi| and |theta - theta commanded| of the true state outside the
# SETTLE_SECONDS after each flight_state change (rad)
ATTITUDE_LIMIT = float(os.environ.get("SOAK_ATTITUDE_LIMIT", "0.05"))
SETTLE_SECONDS = 15.0
# the vehicle is back within this distance of where it started at the end (m)
RETURN_LIMIT = 0.5
# largest |z - z_start| of the true state (m)
ALTITUDE_LIMIT = float(os.environ.get("SOAK_ALTITUDE_LIMIT", "0.2"))
# a pulse is felt when the true body rate about its axis changed over it in
# its direction by at least this share of tau * dt / I. The change read also
# holds the controller's own over those 20 ms (its answer to the sensor
# noise, the fly-back), up to +-0.4 of tau * dt / I in a debug build under
# load (CI: once -0.27 for a pulse taken in full, 20 samples within it, after
# a change of +0.26 just before it), so a single pulse's reading may miss:
# the pulses must be felt on the whole, PULSE_FELT_FRACTION of them each and
# their mean share at least PULSE_MEAN_SHARE (a plant that did not take the
# torque gives a mean near 0)
PULSE_EFFECT_SHARE = 0.25
PULSE_FELT_FRACTION = 0.75
PULSE_MEAN_SHARE = 0.5
# the hexa's principal moments of inertia (kg m^2, Table 5.2; the physical
# frame keeps them): the open-loop rate change of a pulse is tau * dt / I
HEXA_INERTIA = (0.02973, 0.02931, 0.048315)


# the driver counts from the first controllable stabilizer/status it hears,
# which comes up to about 2 s after the launcher's start of the flight (the
# status is sent every second): the last pulse is this long before the end
END_MARGIN = 3.0


def pulse_plan(duration: float) -> list[tuple[float, int, float]]:
    """(start s, body axis 0..2, signed torque N m) of each pulse of a run:
    every second from 1 s to END_MARGIN before the end."""
    plan = []
    k = 0
    t = PULSE_EVERY
    while t <= duration - END_MARGIN:
        plan.append((t, k % 3, PULSE_TORQUE if k % 2 == 0 else -PULSE_TORQUE))
        k += 1
        t += PULSE_EVERY
    return plan


def manoeuvre_plan(duration: float) -> list[tuple[float, float]]:
    """(start s, theta rad) of the flight states a run commands after hover."""
    return [(duration / 3.0, PITCH), (duration / 3.0 + PITCH_SECONDS, 0.0)]


# --- drive ---------------------------------------------------------------------


def drive(out: Path, duration: float) -> int:
    """Publish the pulses and the manoeuvre beside a running launcher (module
    docs); write OUT/driver.json. 0 when everything was published."""
    import rclpy
    from geometry_msgs.msg import Wrench
    from multirotor_msgs.msg import FaultSet, FlightState, StabilizerStatus
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy.init()
    node = rclpy.create_node("soak_detect_driver")
    wrench_pub = node.create_publisher(Wrench, "disturbance", 10)
    flight_pub = node.create_publisher(FlightState, "flight_state", latched)
    report: dict = {"duration": duration, "pulses": [], "flight_states": [],
                    "detected_fault_sets": [], "status_period": None, "error": None}
    ready: list[float] = []
    node.create_subscription(
        StabilizerStatus, "stabilizer/status",
        lambda s: ready.append(time.monotonic()) if s.controllable and not ready else None, 10)
    node.create_subscription(
        FaultSet, "detected_fault_set",
        lambda f: report["detected_fault_sets"].append(
            {"wall_s": time.monotonic(), "failed_motors": list(f.failed_motors)}), latched)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))

    def spin_until(deadline: float, what=lambda: False) -> bool:
        """Spin until `what()` or the monotonic deadline or a stop signal; `what()`."""
        while not stop and not what() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=max(0.0, min(0.005, deadline - time.monotonic())))
        return bool(what())

    def write() -> None:
        t0 = ready[0] if ready else None
        for d in report["detected_fault_sets"]:
            if t0 is not None and "t" not in d:
                d["t"] = d["wall_s"] - t0
        (out / "driver.json").write_text(json.dumps(report, indent=1))

    try:
        if not spin_until(time.monotonic() + 60, lambda: bool(ready)):
            report["error"] = "no controllable stabilizer/status within 60 s"
            return 1
        t0 = ready[0]
        # the plant (and the recorder) must have matched the pulses' writer
        spin_until(time.monotonic() + 5, lambda: wrench_pub.get_subscription_count() >= 2)
        report["disturbance_subscribers"] = wrench_pub.get_subscription_count()

        def set_param(node_name: str, name: str, value: float) -> dict:
            """Set a double parameter through the node's set_parameters service."""
            client = node.create_client(SetParameters, f"/{node_name}/set_parameters")
            if not spin_until(time.monotonic() + 10, client.service_is_ready):
                return {"value": value, "successful": False,
                        "reason": f"no /{node_name}/set_parameters service"}
            req = SetParameters.Request()
            req.parameters = [Parameter(name=name, value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=value))]
            fut = client.call_async(req)
            spin_until(time.monotonic() + 10, fut.done)
            r = fut.result() if fut.done() else None
            return {"value": value,
                    "successful": bool(r and r.results and r.results[0].successful),
                    "reason": r.results[0].reason if r and r.results else "no answer"}

        report["status_period"] = set_param("detector_node", "status_period", STATUS_PERIOD)
        # the plant ends each pulse itself after exactly PULSE_SECONDS of
        # simulated time (a wall-clock zero wrench would land late or early
        # by the plant's catch-up under load)
        report["disturbance_duration"] = set_param("plant_node", "disturbance_duration",
                                                   PULSE_SECONDS)
        if not report["disturbance_duration"]["successful"]:
            report["error"] = f"plant_node disturbance_duration: {report['disturbance_duration']}"
            return 1

        events = [(t, "pulse", (axis, tau)) for t, axis, tau in pulse_plan(duration)]
        events += [(t, "flight", theta) for t, theta in manoeuvre_plan(duration)]
        events.sort(key=lambda e: e[0])
        for t, kind, what in events:
            if not spin_until(t0 + t) and stop:
                break
            if kind == "flight":
                flight_pub.publish(FlightState(theta=float(what)))
                report["flight_states"].append({"t": time.monotonic() - t0, "theta": what})
                continue
            axis, tau = what
            w = Wrench()
            setattr(w.torque, "xyz"[axis], float(tau))
            on = time.monotonic()
            wrench_pub.publish(w)
            # the plant has ended the pulse by then; the zero wrench is a
            # backstop (a no-op for the plant)
            spin_until(on + ZERO_AFTER)
            wrench_pub.publish(Wrench())
            report["pulses"].append({"t": on - t0, "axis": axis, "torque": tau})
        # until the script stops it after the launcher (at most a minute more)
        spin_until(t0 + duration + 60)
        return 0
    except Exception as e:  # noqa: BLE001 - said in the report, not lost
        report["error"] = f"{type(e).__name__}: {e}"
        return 1
    finally:
        write()
        node.destroy_node()
        rclpy.try_shutdown()


# --- judge ---------------------------------------------------------------------


def read_json(path: Path, last_line: bool = False):
    """A JSON file (or its last line), None when missing or unreadable."""
    try:
        text = path.read_text()
        return json.loads(text.strip().splitlines()[-1] if last_line else text)
    except (OSError, ValueError, IndexError):
        return None


def plant_disturbances(log: str) -> list[tuple[float, list[float]]]:
    """(simulated time s, torque N m) of every wrench the plant took or ended
    (a zero torque), in order, from its log."""
    rx = re.compile(r"t = ([0-9.]+) s: disturbance (?:force \[[^\]]*\] N, torque \[([^\]]*)\] Nm|ended)")
    return [(float(m.group(1)),
             [float(x) for x in m.group(2).split(",")] if m.group(2) else [0.0, 0.0, 0.0])
            for m in rx.finditer(log)]


def read_bag(path: Path, topics: list[str]) -> dict[str, list]:
    """Decoded messages of `topics`, each list in the order logged."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {t: [] for t in topics}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            out[channel.topic].append((message.log_time, decoded))
    return out


def stamp(m) -> float:
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def judge(out: Path, duration: float) -> int:
    """Judge a run from OUT. Passes when

    - nothing was declared: no `detected_fault_set` with a motor (the bag, the
      driver), no `detector/status` with a detected motor or an event, no
      "detected" line in the detector's log, no event in the launcher's summary;
    - the vehicle held, on the true state (`state_truth`): tilt below
      SOAK_TILT_LIMIT (0.5 rad) at any time; |phi| and |theta - theta
      commanded| below SOAK_ATTITUDE_LIMIT (0.05 rad) from SETTLE_SECONDS
      (15 s) after each flight_state change on; |z - z0| below
      SOAK_ALTITUDE_LIMIT (0.2 m); back within RETURN_LIMIT (0.5 m) of where
      it started at the end; the launcher ended without error;
    - every process (the four nodes, the launcher, the recorder, the driver)
      was alive at the end;
    - every planned pulse was applied: the plant logged the torque and its end
      PULSE_SECONDS (± 1.5 ms) of simulated time later; and the pulses were
      felt: the true body rate about a pulse's axis changed over it in its
      direction by at least a quarter of the open-loop tau * dt / I for three
      quarters of them, and by half of it on average;
    - the flight states were published and recorded, and the recorder lost no
      message of the detector's topics.
    """
    problems: list[str] = []
    launch = read_json(out / "launch.json", last_line=True)
    driver = read_json(out / "driver.json")
    rec = read_json(out / "record_stats.json")
    statuses = read_json(out / "statuses.json") or {}
    if launch is None:
        problems.append(f"no launcher summary; see {out}/launch.log")
    if driver is None:
        problems.append(f"no driver report; see {out}/driver.log")
    elif driver.get("error"):
        problems.append(f"driver: {driver['error']}")
    if rec is None:
        problems.append(f"the recorder wrote no stats; see {out}/bag.log")

    # every process alive to the end
    alive = {}
    try:
        with open(out / "samples.csv") as f:
            for row in csv.DictReader(f):
                alive[row["process"]] = float(row["t"])
    except OSError:
        pass
    last_t = max(alive.values(), default=0.0)
    for name in ["plant_node", "allocator_node", "stabilizer_node", "detector_node",
                 "multirotor_launch", "bag", "driver"]:
        if name not in alive:
            problems.append(f"{name}: never seen running")
        elif alive[name] < last_t - 3:
            problems.append(f"{name}: gone at {alive[name]:.0f} s, before the end ({last_t:.0f} s)")
    # (the launcher exits 3 when its own "held" is false)
    for name, status in statuses.items():
        if status != 0:
            problems.append(f"{name} exited with {status}; see {out}/{name.replace('multirotor_', '')}.log")
    if launch is not None and launch.get("error"):
        problems.append(f"launcher: {launch['error'][:300]}")

    # the plant's log: the wrenches it took, and the simulated time reached
    logs = out / "logs"
    plant_log = (logs / "plant_node.log").read_text(errors="replace") \
        if (logs / "plant_node.log").exists() else ""
    detector_log = (logs / "detector_node.log").read_text(errors="replace") \
        if (logs / "detector_node.log").exists() else ""
    wrenches = plant_disturbances(plant_log)
    stops = re.findall(r"stopping at t = ([0-9.]+) s", plant_log)
    plant_t = float(stops[-1]) if stops else None
    detector_lines = [line for line in detector_log.splitlines() if ": detected " in line]
    if detector_lines:
        problems.append(f"the detector logged declarations: {detector_lines[:3]}")

    # the bag
    bag_path = out / "soak.mcap"
    topics = ["/state_truth", "/detector/status", "/detected_fault_set", "/flight_state",
              "/disturbance"]
    try:
        bag = read_bag(bag_path, topics)
    except Exception as e:  # noqa: BLE001 - a damaged bag is a finding
        bag = {t: [] for t in topics}
        problems.append(f"cannot read {bag_path}: {type(e).__name__}: {e}")
    truth = [m for _, m in bag["/state_truth"]]
    status = [m for _, m in bag["/detector/status"]]
    # (detected_fault_set is latched and published once at the detector's
    # start, maybe before the recorder matched it: the driver's transient-local
    # reader is the one that must have heard it)
    for name in topics:
        if not bag[name] and name != "/detected_fault_set":
            problems.append(f"{name}: nothing recorded")

    # declarations
    declared_sets = [list(m.failed_motors) for _, m in bag["/detected_fault_set"]
                     if len(m.failed_motors)]
    declared_status = sum(1 for m in status if len(m.detected_motors) or m.last_event_motor)
    driver_sets = [d["failed_motors"] for d in (driver or {}).get("detected_fault_sets", [])
                   if d["failed_motors"]]
    launch_det = (launch or {}).get("detection") or {}
    launch_events = launch_det.get("events") or []
    declarations = len(declared_sets) + len(driver_sets) + len(launch_events) \
        + (1 if declared_status else 0) + len(detector_lines)
    if declared_sets or driver_sets:
        problems.append(f"detected_fault_set with motors: {(declared_sets or driver_sets)[:5]}")
    if declared_status:
        problems.append(f"{declared_status} detector/status messages with a detected motor or an event")
    if launch_events or launch_det.get("detected_motors"):
        problems.append(f"the launcher saw events {launch_events[:5]}")
    if driver is not None and not (driver.get("detected_fault_sets")):
        problems.append("the driver never heard detected_fault_set (not even the empty set)")

    # the detector's margin
    norms = [m.residual_norm for m in status if len(m.residual)]
    threshold = status[-1].threshold if status else None
    max_norm = max(norms, default=None)
    above = sum(1 for x in norms if threshold is not None and x > threshold)
    candidates_above = sum(1 for m in status if len(m.candidate_sizes))
    samples_seen = len({(m.header.stamp.sec, m.header.stamp.nanosec) for m in status})

    # the flight, on the true state: tilt at any time; attitude against what
    # was commanded once settled; altitude; back where it started at the end
    commanded = commanded_theta(bag["/state_truth"], bag["/flight_state"])
    max_tilt = max_phi = max_theta_err = 0.0
    z0 = truth[0].position.z if truth else None
    z_min = z_max = z0
    horiz = 0.0
    for (_, m), (theta_cmd, since) in zip(bag["/state_truth"], commanded):
        max_tilt = max(max_tilt, abs(m.theta), abs(m.phi))
        if since >= SETTLE_SECONDS:
            max_phi = max(max_phi, abs(m.phi))
            max_theta_err = max(max_theta_err, abs(m.theta - theta_cmd))
        z_min, z_max = min(z_min, m.position.z), max(z_max, m.position.z)
        horiz = max(horiz, math.hypot(m.position.x - truth[0].position.x,
                                      m.position.y - truth[0].position.y))
    alt_err = max(abs(z_max - z0), abs(z_min - z0)) if z0 is not None else None
    end_distance = math.hypot(truth[-1].position.x - truth[0].position.x,
                              truth[-1].position.y - truth[0].position.y) if truth else None
    if truth:
        if max_tilt >= TILT_LIMIT:
            problems.append(f"tilt {max_tilt:.3f} rad (limit {TILT_LIMIT})")
        if max(max_phi, max_theta_err) >= ATTITUDE_LIMIT:
            problems.append(f"attitude off the command by {max(max_phi, max_theta_err):.3f} rad "
                            f"once settled (limit {ATTITUDE_LIMIT})")
        if alt_err >= ALTITUDE_LIMIT:
            problems.append(f"altitude off by {alt_err:.3f} m (limit {ALTITUDE_LIMIT})")
        if end_distance >= RETURN_LIMIT:
            problems.append(f"{end_distance:.2f} m from the start at the end (limit {RETURN_LIMIT})")
    pitched = [m.theta for _, m in bag["/flight_state"]]
    if driver is not None and len(driver.get("flight_states", [])) != 2:
        problems.append(f"{len(driver.get('flight_states', []))} flight states published, not 2")
    if pitched != [PITCH, 0.0]:
        problems.append(f"flight_state recorded {pitched}, not [{PITCH}, 0.0]")

    # the pulses: logged by the plant, and their effect on the true body rates
    planned = pulse_plan(duration)
    published = (driver or {}).get("pulses", [])
    applied = []
    for i, (t, w) in enumerate(wrenches):
        if not any(abs(x) > 0 for x in w):
            continue
        axis = max(range(3), key=lambda k: abs(w[k]))
        end = next((t2 for t2, w2 in wrenches[i + 1:]), None)
        applied.append({"t": t, "axis": axis, "torque": w[axis],
                        "seconds": None if end is None else end - t})
    rates = [(stamp(m), (m.body_rates.x, m.body_rates.y, m.body_rates.z)) for m in truth]
    stamps = [t for t, _ in rates]
    effects = []
    for p in applied:
        if p["seconds"] is None:
            continue
        i_before = last_at(stamps, p["t"])
        i_after = last_at(stamps, p["t"] + p["seconds"])
        if i_before is None or i_after is None:
            continue
        (t_before, before), (t_after, after) = rates[i_before], rates[i_after]
        d = after[p["axis"]] - before[p["axis"]]
        open_loop = p["torque"] * p["seconds"] / HEXA_INERTIA[p["axis"]]
        p["rate_change"] = d
        # how far the true states the change is read from lie from the
        # pulse's edges, and how many lie within it: a weak effect read
        # across missing samples says so (the 1 kHz plant publishes one a step)
        p["sample_before_s"] = round(p["t"] - t_before, 6)
        p["sample_after_s"] = round(p["t"] + p["seconds"] - t_after, 6)
        # the same-length change just before the pulse, as a share of the
        # pulse's open-loop change: the controller's own manoeuvre (the
        # fly-back, its answer to the sensor noise) that the reading includes
        i_earlier = last_at(stamps, p["t"] - p["seconds"])
        p["trend_before_share"] = (
            None if i_earlier is None or not open_loop else
            round((before[p["axis"]] - rates[i_earlier][1][p["axis"]]) / open_loop, 3))
        p["samples_within"] = i_after - i_before
        p["share_of_open_loop"] = d / open_loop if open_loop else None
        effects.append(p)
    shares = [p["share_of_open_loop"] or 0.0 for p in effects]
    weak = [p for p, share in zip(effects, shares) if share < PULSE_EFFECT_SHARE]
    mean_share = sum(shares) / len(shares) if shares else None
    if len(published) != len(planned):
        problems.append(f"{len(published)} pulses published, {len(planned)} planned")
    if len(applied) != len(planned):
        problems.append(f"the plant took {len(applied)} pulses, {len(planned)} planned")
    unended = [p for p in applied if p["seconds"] is None]
    if unended:
        problems.append(f"{len(unended)} pulses not ended by a zero wrench")
    if len(effects) != len(applied):
        problems.append(f"{len(applied) - len(effects)} pulses without state_truth around them")
    off = [p for p in applied if p["seconds"] is not None
           and abs(p["seconds"] - PULSE_SECONDS) > 1.5e-3]
    if off:
        problems.append(f"{len(off)} pulses not {PULSE_SECONDS} s long, e.g. {off[:2]}")
    if effects and len(weak) > (1.0 - PULSE_FELT_FRACTION) * len(effects):
        problems.append(f"{len(weak)} of {len(effects)} pulses with too small an effect "
                        f"(at most {1.0 - PULSE_FELT_FRACTION:.0%} may be), e.g. {weak[:2]}")
    if mean_share is not None and mean_share < PULSE_MEAN_SHARE:
        problems.append(f"the pulses' mean effect {mean_share:.2f} of open loop "
                        f"(at least {PULSE_MEAN_SHARE})")
    durations = [p["seconds"] for p in applied if p["seconds"] is not None]

    if rec is not None:
        for t in ("/detector/status", "/detected_fault_set", "/state_truth", "/disturbance"):
            lost = rec.get("topics", {}).get(t, {}).get("lost", 0)
            if lost:
                problems.append(f"{t}: {lost} messages lost in recording")

    summary = {
        "seconds": duration,
        "passed": not problems,
        "problems": problems,
        "declarations": declarations,
        "pulses": {"planned": len(planned), "published": len(published), "applied": len(applied),
                   "torque_nm": PULSE_TORQUE,
                   "simulated_seconds_min": min(durations, default=None),
                   "simulated_seconds_max": max(durations, default=None),
                   "measured": len(effects), "felt": len(effects) - len(weak),
                   "share_of_open_loop_min": min(shares, default=None),
                   "share_of_open_loop_mean": mean_share,
                   "weakest": min(effects, key=lambda p: p["share_of_open_loop"] or 0.0,
                                  default=None)},
        "manoeuvre": {"theta": PITCH, "flight_states_recorded": pitched},
        "detector": {"threshold": threshold, "max_residual_norm": max_norm,
                     "max_over_threshold": (max_norm / threshold) if max_norm and threshold else None,
                     "statuses": len(status), "samples_seen": samples_seen,
                     "statuses_above_threshold": above,
                     "statuses_with_candidates": candidates_above,
                     "status_period": (driver or {}).get("status_period")},
        "flight": {"max_tilt": max_tilt, "settled_max_phi": max_phi,
                   "settled_max_theta_error": max_theta_err, "end_distance_m": end_distance,
                   "z_start": z0, "z_min": z_min, "z_max": z_max, "max_altitude_error": alt_err,
                   "max_horizontal_m": horiz, "states_truth": len(truth),
                   "plant_simulated_s": plant_t},
        "limits": {"tilt": TILT_LIMIT, "attitude_settled": ATTITUDE_LIMIT,
                   "settle_seconds": SETTLE_SECONDS, "altitude": ALTITUDE_LIMIT,
                   "return": RETURN_LIMIT,
                   "pulse_effect_share": PULSE_EFFECT_SHARE,
                   "pulse_felt_fraction": PULSE_FELT_FRACTION,
                   "pulse_mean_share": PULSE_MEAN_SHARE},
        "launch": None if launch is None else {
            k: launch.get(k) for k in ("held", "states", "wall_seconds", "max_tilt_before_fault",
                                       "max_altitude_error", "error")},
        "recorder": None if rec is None else {k: rec.get(k) for k in
                                              ("received", "written", "lost", "before_match")},
        "load_before": read_json(out / "load.json"),
        "output": str(out),
    }
    (out / "soak_detect.json").write_text(json.dumps(summary, indent=1))

    f = lambda x, d=4: "-" if x is None else f"{x:.{d}f}"  # noqa: E731
    print(f"soak_detect: {duration:.0f} s realtime hexa hover, --detect, output {out}")
    print(f"  {'declarations':34} {declarations} (detected_fault_set, detector/status, log, launcher)")
    print(f"  {'pulses planned/published/applied':34} {len(planned)}/{len(published)}/{len(applied)}"
          f" of {PULSE_TORQUE} N m, {f(min(durations, default=None))}–"
          f"{f(max(durations, default=None))} s simulated each")
    print(f"  {'pulse effect / open loop':34} min {f(min(shares, default=None), 2)}, "
          f"mean {f(summary['pulses']['share_of_open_loop_mean'], 2)} (limits: ≥ {PULSE_EFFECT_SHARE} "
          f"for {PULSE_FELT_FRACTION:.0%} of them, mean ≥ {PULSE_MEAN_SHARE})")
    print(f"  {'largest residual / threshold':34} {f(max_norm, 2)} / {f(threshold, 1)}"
          f" ({above} of {len(norms)} statuses above, {samples_seen} samples seen)")
    print(f"  {'largest tilt (true)':34} {f(max_tilt)} rad (limit {TILT_LIMIT}); settled "
          f"|phi| {f(max_phi)}, |theta - commanded| {f(max_theta_err)} (limit {ATTITUDE_LIMIT})")
    print(f"  {'altitude (true)':34} {f(z_min, 3)}–{f(z_max, 3)} m from {f(z0, 3)} "
          f"(error {f(alt_err, 3)}, limit {ALTITUDE_LIMIT})")
    print(f"  {'horizontal (true)':34} at most {f(horiz, 2)} m away (the manoeuvre), "
          f"{f(end_distance, 3)} m at the end (limit {RETURN_LIMIT})")
    print(f"  {'pitch manoeuvre':34} flight_state theta {pitched} "
          f"({PITCH} rad for {PITCH_SECONDS} s from a third of the run)")
    if plant_t is not None:
        print(f"  {'plant simulated':34} {plant_t:.1f} s, {len(truth)} true states recorded")
    print("  " + ("PASSED" if not problems else "FAILED: " + "; ".join(problems)))
    print(json.dumps(summary))
    return 0 if not problems else 1


def commanded_theta(truth_log: list, flight_log: list) -> list[tuple[float, float]]:
    """The theta commanded as of each true state, and the seconds since it was
    (since the start before any): the last flight_state the recorder logged
    before the state (both logged on the same wall clock)."""
    changes = sorted((t, m.theta) for t, m in flight_log)
    out, k, theta = [], 0, 0.0
    since = truth_log[0][0] if truth_log else 0
    for t, _ in truth_log:
        while k < len(changes) and changes[k][0] <= t:
            theta, since = changes[k][1], changes[k][0]
            k += 1
        out.append((theta, (t - since) * 1e-9 if k else float("inf")))
    return out


def last_at(stamps: list[float], t: float) -> int | None:
    """The index of the last true state stamped at or before t (sorted stamps)."""
    i = bisect.bisect_right(stamps, t + 1e-9)
    return i - 1 if i else None


def main(argv: list[str]) -> int:
    if len(argv) != 4 or argv[1] not in ("drive", "judge"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    out, duration = Path(argv[2]), float(argv[3])
    return drive(out, duration) if argv[1] == "drive" else judge(out, duration)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
