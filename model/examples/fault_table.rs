//! The 300 fault sets of the thesis (quad n ≤ 2, hexa n ≤ 3, octo n ≤ 6) in
//! the physical model (drag, 30 ms motor lag, ground): how each one is
//! flown (docs/physics.md). A flight of 15 s from a 0.01 rad pitch checks
//! the verdict: held (tilt < 1e-3 rad) or, where the stabilizer cannot
//! hold, landed (touchdown ≤ 0.5 m/s, tilt < 0.1 rad).
//!
//! `cargo run --release -p multirotor_model --example fault_table`

use multirotor_model::scenario::{cannot_hold, run, stabilizer_for, Scenario, StabilizerConfig};
use multirotor_model::{Allocator, Dynamics, FaultSet, FaultType, FlightState, Frame, FrameKind};

fn main() {
    let mut rows: Vec<(String, usize, usize)> = Vec::new();
    let mut bad = Vec::new();
    let mut lands = Vec::new();
    for kind in FrameKind::ALL {
        let (mut infeasible, mut robust, mut spinning, mut landing, mut other) = (0, 0, 0, 0, 0);
        for faults in FaultSet::all_in_thesis(kind) {
            let frame = Frame::physical(kind);
            let a = Allocator::new(frame.clone(), faults)
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            if a.fault_type == FaultType::Infeasible {
                infeasible += 1;
                continue;
            }
            let d = Dynamics::new(frame.clone(), faults).unwrap();
            let law = match stabilizer_for(&d, &a, &StabilizerConfig::default()) {
                Ok(l) => l,
                Err(e) => {
                    other += 1;
                    bad.push(format!("{kind} {}: no law ({e})", faults.label()));
                    continue;
                }
            };
            let verdict = if law.op.is_spinning() {
                spinning += 1;
                "spin"
            } else if cannot_hold(&law) {
                landing += 1;
                lands.push(format!("{kind} {}", faults.label()));
                "land"
            } else {
                robust += 1;
                "hold"
            };
            let mut sc = Scenario::new(frame, faults);
            sc.duration = 15.0;
            sc.step = 1e-3;
            sc.initial_offset = [0.0, 0.01, 0.0];
            sc.stabilizer = Some(StabilizerConfig::default());
            let r = run(&sc, |_| {}).unwrap();
            let s = r.final_state;
            let tilt = (s.x[1].cos() * s.x[2].cos()).clamp(-1.0, 1.0).acos();
            let ok = match verdict {
                "land" => {
                    r.on_ground
                        && r.touchdown
                            .is_some_and(|t| t.impact_speed <= 0.5 && t.tilt < 0.1)
                }
                _ => !r.on_ground && tilt < 1e-3,
            };
            if !ok {
                bad.push(format!(
                    "{kind} {} ({verdict}): tilt {tilt:.3e}, on ground {}, {:?}",
                    faults.label(),
                    r.on_ground,
                    r.touchdown
                ));
            }
        }
        println!("| {kind} | {robust} | {spinning} | {landing} | {infeasible} | {other} |");
        rows.push((kind.to_string(), robust, landing));
    }
    println!("\ncannot hold, land: {}", lands.join(", "));
    println!(
        "flights that did not do what their verdict says: {}",
        bad.len()
    );
    for b in bad {
        println!("  {b}");
    }
}
