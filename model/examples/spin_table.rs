//! The steady type II spin ψ̇* of every type II fault set of the thesis's three
//! frames with drag (docs/physics.md), at 0.5×, 1× and 2× the drag
//! coefficients, and whether the spinning operating point is flown:
//! Theorem 7 at ψ̇* with the motors that can move both ways, and a 30 s flight
//! (drag, 30 ms motor lag) from a 0.02 rad pitch that must end within 2 % of
//! ψ̇* with the tilt below 1e-3 rad.
//!
//! `cargo run --release -p multirotor_model --example spin_table`

use multirotor_model::scenario::{run, Scenario, StabilizerConfig};
use multirotor_model::{Allocator, FaultSet, FaultType, FlightState, Frame, FrameKind, RotorDrag};

fn main() {
    println!("| frame | failed | ψ̈(0) rad/s² | ψ̇* rad/s at 0.5× / 1× / 2× | I33/γ s (1×) | two-sided motors | flown at 0.5× / 1× / 2× (1×: ψ̇ after 30 s, tilt) |");
    println!("|---|---|---|---|---|---|---|");
    let mut counts = (0, 0);
    let mut statics = Vec::new();
    for kind in FrameKind::ALL {
        for faults in FaultSet::all_in_thesis(kind) {
            let frame = |f: f64| {
                Frame::physical(kind)
                    .with_drag(Some(RotorDrag::thesis_scaled().times(f)))
                    .unwrap()
            };
            let solve = |f: f64| {
                Allocator::new(frame(f), faults)
                    .unwrap()
                    .solve(&FlightState::hover())
                    .unwrap()
            };
            let a = solve(1.0);
            if a.fault_type != FaultType::TypeII {
                continue;
            }
            if a.psi_ddot == 0.0 {
                statics.push(faults.label());
                continue;
            }
            counts.0 += 1;
            let stars: Vec<String> = [0.5, 1.0, 2.0]
                .iter()
                .map(|&f| match solve(f).psi_dot_equilibrium {
                    Some(r) => format!("{r:.3}"),
                    None => "none".into(),
                })
                .collect();
            let d = multirotor_model::Dynamics::new(frame(1.0), faults).unwrap();
            let u = a.u.unwrap();
            let gamma = d
                .drag()
                .unwrap()
                .yaw_damping(&d.rotor_rad_s(&u)[..kind.motors()]);
            let op = multirotor_model::OperatingPoint::from_allocation(&a).unwrap();
            let lin = multirotor_model::linearize::linearize(&d, &op).unwrap();
            let two: Vec<usize> = lin.two_sided_motors().iter().map(|j| j + 1).collect();
            let mut verdicts = Vec::new();
            let mut at_1 = String::new();
            for f in [0.5, 1.0, 2.0] {
                let mut sc = Scenario::new(frame(f), faults);
                sc.duration = 30.0;
                sc.step = 1e-3;
                sc.initial_offset = [0.0, 0.02, 0.0];
                sc.stabilizer = Some(StabilizerConfig::default());
                let star = solve(f).psi_dot_equilibrium.unwrap_or(0.0);
                let v = match run(&sc, |_| {}) {
                    Ok(r) if r.stabilizer_error.is_none() => {
                        let s = r.final_state;
                        let tilt = (s.x[1].cos() * s.x[2].cos()).clamp(-1.0, 1.0).acos();
                        let ok = (s.xdot[0] - star).abs() < 0.02 * star.abs() && tilt < 1e-3;
                        if f == 1.0 {
                            at_1 = format!("{:.3}, {:.1e}", s.xdot[0], tilt);
                        }
                        if ok { "yes" } else { "NO" }.to_string()
                    }
                    Ok(r) => format!("no law ({})", r.stabilizer_error.unwrap_or_default()),
                    Err(e) => format!("error ({e})"),
                };
                verdicts.push(v);
            }
            if verdicts.iter().all(|v| v == "yes") {
                counts.1 += 1;
            }
            let flown = format!("{} ({at_1})", verdicts.join(" / "));
            println!(
                "| {kind} | {} | {:.4} | {} | {:.3} | {:?} | {flown} |",
                faults.label(),
                a.psi_ddot,
                stars.join(" / "),
                kind_izz(kind) / gamma,
                two
            );
        }
    }
    println!("\n{} spinning type II fault sets, {} flown at their spin at all three coefficients; type II without yaw torque (no spin, ψ̇* = 0): {}", counts.0, counts.1, statics.join(" "));
}

fn kind_izz(kind: FrameKind) -> f64 {
    Frame::thesis(kind).params().inertia[2]
}
