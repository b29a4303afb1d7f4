//! The launcher's summary: text, or JSON with `--json`.

use std::path::Path;

use multirotor_model::{FaultSet, PartialFaults};
use multirotor_msgs::msg;
use multirotor_ros::convert;
use serde_json::json;

use crate::flight::{Flight, Track};
use crate::Args;

/// What "held" means: largest tilt after the fault (rad) and altitude error (m).
pub const TILT_LIMIT: f64 = 0.05;
/// With `--detect` the controller reacts only once the detector has found the
/// fault (docs/detection.md): the tilt it may reach meanwhile.
pub const DETECT_TILT_LIMIT: f64 = 0.1;
pub const ALTITUDE_LIMIT: f64 = 0.2;

/// The tilt limit of a flight.
pub fn tilt_limit(args: &Args) -> f64 {
    if args.detect {
        DETECT_TILT_LIMIT
    } else {
        TILT_LIMIT
    }
}

/// The figures the summary judges on, and whether they are the truth's: with
/// `--detect` those of the exact `state_truth` (once any arrived), else those
/// of `state`.
pub fn judged(f: &Flight) -> (&Track, bool) {
    match f.truth.as_ref().filter(|t| t.states > 0) {
        Some(t) => (t, true),
        None => (&f.track, false),
    }
}

/// Whether the vehicle held: no error, tilt and altitude within the limits.
pub fn held(f: &Flight, args: &Args) -> bool {
    let (track, _) = judged(f);
    f.error.is_none()
        && track.max_tilt_after < tilt_limit(args)
        && track.max_alt_err < ALTITUDE_LIMIT
}

/// Print the summary on stdout.
pub fn print(
    args: &Args,
    faults: &FaultSet,
    partial: &PartialFaults,
    f: &Flight,
    wall_s: f64,
    nodes: &[String],
    log_dir: &Path,
) {
    let (track, on_truth) = judged(f);
    let last = f.track.last.clone().unwrap_or_default();
    let t0 = f.track.t0.unwrap_or(0.0);
    let ft = f
        .allocation
        .as_ref()
        .map(|a| convert::fault_type_label(a.fault_type))
        .unwrap_or("unknown");
    let held = held(f, args);
    let tilt_limit = tilt_limit(args);
    let mode = if args.is_lockstep() {
        "lockstep"
    } else {
        "realtime"
    };
    if args.json {
        let summary = json!({
            "frame": args.vehicle.clone().unwrap_or_else(|| args.frame.name().to_string()),
            "failed_motors": faults.failed_motors(),
            "partial_faults": partial.label(),
            "fail_at": args.fail_at,
            "duration": args.duration,
            "mode": mode,
            "active": !args.passive,
            "fault_type": ft,
            "allocation_rpm": f.allocation.as_ref().map(|a| a.rpm.clone()),
            "max_tilt_before_fault": track.max_tilt_before,
            "max_tilt_after_fault": track.max_tilt_after,
            "max_altitude_error": track.max_alt_err,
            "judged_on": if on_truth { "state_truth" } else { "state" },
            "estimate": on_truth.then(|| json!({
                "max_tilt_before_fault": f.track.max_tilt_before,
                "max_tilt_after_fault": f.track.max_tilt_after,
                "max_altitude_error": f.track.max_alt_err,
            })),
            "held": held,
            "states": f.track.states,
            "wall_seconds": wall_s,
            "final": {
                "t": last.header.stamp.as_secs_f64() - t0,
                "psi": last.psi, "theta": last.theta, "phi": last.phi,
                "psi_dot": last.psi_dot, "theta_dot": last.theta_dot, "phi_dot": last.phi_dot,
                "position": [last.position.x, last.position.y, last.position.z],
                "velocity": [last.velocity.x, last.velocity.y, last.velocity.z],
                "rpm": last.rpm,
            },
            "stabilizer": f.last_status.as_ref().map(|s| s.message.clone()),
            "detection": args.detect.then(|| json!({
                "detected_motors": f.detection.as_ref().map(|d| d.detected_motors.clone()),
                "fault_published_t": f.fault_t,
                "events": f.detected_at.iter().map(|(t, m, failed, kind, value)| json!({
                    "t": t, "motor": m, "failed": failed,
                    "kind": match *kind {
                        msg::DetectorStatus::EVENT_FAILED => "failed",
                        msg::DetectorStatus::EVENT_RESTORED => "restored",
                        msg::DetectorStatus::EVENT_DEGRADED => "degraded",
                        msg::DetectorStatus::EVENT_STUCK => "stuck",
                        _ => "none",
                    },
                    "value": value,
                })).collect::<Vec<_>>(),
                "effectiveness": f.detection.as_ref().map(|d| d.effectiveness.clone()),
                "effectiveness_confidence": f.detection.as_ref().map(|d| d.effectiveness_confidence.clone()),
                "effectiveness_observable": f.detection.as_ref().map(|d| d.effectiveness_observable.clone()),
            })),
            "error": f.error,
            "logs": log_dir.display().to_string(),
        });
        println!("{summary}");
        return;
    }
    let fmt_rpm = |v: &[f64]| {
        v.iter()
            .map(|w| format!("{w:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "multirotor_launch: {}, motors {} fail at t = {} s, stabilizer {}, {mode}, {} s simulated ({} states in {:.1} s wall)",
        args.vehicle.as_deref().unwrap_or(args.frame.name()),
        faults.label(),
        args.fail_at,
        if args.passive { "off" } else { "on" },
        args.duration,
        f.track.states,
        wall_s
    );
    println!(
        "  fault type      {ft}{}",
        f.allocation
            .as_ref()
            .map(|a| format!(
                " (feed-forward rpm [{}], ψ̈ = {:.4} rad/s²)",
                fmt_rpm(&a.rpm),
                a.psi_ddot
            ))
            .unwrap_or_default()
    );
    println!(
        "  largest tilt    {:.3e} rad ({:.3}°) after the fault, {:.3e} rad before",
        track.max_tilt_after,
        track.max_tilt_after.to_degrees(),
        track.max_tilt_before
    );
    println!(
        "  altitude error  {:.3e} m (largest |r3 − {:.3} m|){}",
        track.max_alt_err,
        track.r3_0,
        if on_truth {
            format!(
                "; on the exact state_truth (the noisy estimate: tilt {:.3e} rad after, altitude {:.3e} m)",
                f.track.max_tilt_after, f.track.max_alt_err
            )
        } else {
            String::new()
        }
    );
    println!(
        "  final           t = {:.3} s, r = ({:.4}, {:.4}, {:.4}) m, ψ θ φ = ({:.5}, {:.5}, {:.5}) rad, rpm [{}]",
        last.header.stamp.as_secs_f64() - t0,
        last.position.x,
        last.position.y,
        last.position.z,
        last.psi,
        last.theta,
        last.phi,
        fmt_rpm(&last.rpm)
    );
    if let Some(s) = &f.last_status {
        println!("  stabilizer      {}", s.message);
    }
    println!(
        "  held            {} (tilt after the fault < {tilt_limit} rad, altitude error < {ALTITUDE_LIMIT} m)",
        if held { "yes" } else { "NO" }
    );
    println!("  nodes           {}", nodes.join("; "));
    println!("  logs            {}", log_dir.display());
}
