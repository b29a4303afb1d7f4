//! Position hold over the 300 fault sets of the thesis in the physical model
//! (drag, 30 ms motor lag, ground; docs/position.md): every fault set that
//! can hold (static or spinning) flies 20 s from ±1° of pitch and of roll
//! with the default position loop, and once a move to (2, −1, 4) from
//! (0, 0, 3). Printed per frame: how many hold within 1 cm and below
//! 5 mm/s after 20 s, the worst final error and peak position excursion,
//! whether thrust, pitch or roll was ever lost (degraded steps), and the
//! move's worst final error after 20 s.
//!
//! `cargo run --release -p multirotor_model --example position_table`

use multirotor_model::scenario::{cannot_hold, run, stabilizer_for, Scenario, StabilizerConfig};
use multirotor_model::{
    Allocator, Dynamics, FaultSet, FaultType, FlightState, Frame, FrameKind, PositionParams,
};

fn main() {
    let one = 1f64.to_radians();
    let mut bad = Vec::new();
    let mut degraded_cases = Vec::new();
    println!("| frame | holdable | held (4 tilts each) | worst final error m | worst peak excursion m | degraded steps | move: worst error after 20 s m |");
    println!("|---|---|---|---|---|---|---|");
    for kind in FrameKind::ALL {
        let (mut holdable, mut held) = (0, 0);
        let (mut worst, mut peak, mut degraded, mut worst_move) = (0.0f64, 0.0f64, 0usize, 0.0f64);
        for faults in FaultSet::all_in_thesis(kind) {
            let frame = Frame::physical(kind);
            let a = Allocator::new(frame.clone(), faults)
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            if a.fault_type == FaultType::Infeasible {
                continue;
            }
            let d = Dynamics::new(frame.clone(), faults).unwrap();
            let Ok(law) = stabilizer_for(&d, &a, &StabilizerConfig::default()) else {
                continue;
            };
            if cannot_hold(&law) {
                continue;
            }
            holdable += 1;
            let mut all = true;
            let scenario = |offset: [f64; 3]| {
                let mut sc = Scenario::new(frame.clone(), faults);
                sc.duration = 20.0;
                sc.step = 1e-3;
                sc.initial_offset = offset;
                sc.stabilizer = Some(StabilizerConfig::default());
                sc.position = Some(PositionParams::default());
                sc
            };
            for offset in [
                [0.0, one, 0.0],
                [0.0, -one, 0.0],
                [0.0, 0.0, one],
                [0.0, 0.0, -one],
            ] {
                let sc = scenario(offset);
                let mut excursion = 0.0f64;
                let r = match run(&sc, |smp| {
                    let s = smp.plant.state_vector();
                    excursion =
                        excursion.max((s[6].powi(2) + s[7].powi(2) + (s[8] - 3.0).powi(2)).sqrt());
                }) {
                    Ok(r) => r,
                    Err(e) => {
                        all = false;
                        bad.push(format!(
                            "{kind} {} from {offset:?}: lost ({e})",
                            faults.label()
                        ));
                        continue;
                    }
                };
                let e = r.position_error.unwrap_or(f64::INFINITY);
                let v = r.final_state.rdot.iter().map(|x| x * x).sum::<f64>().sqrt();
                worst = worst.max(e);
                peak = peak.max(excursion);
                degraded += r.degraded_steps;
                if r.degraded_steps > 0 {
                    let mut base = scenario(offset);
                    base.position = None;
                    let without = run(&base, |_| {}).map_or(usize::MAX, |b| b.degraded_steps);
                    degraded_cases.push(format!(
                        "{kind} {} from {offset:?}: {} degraded steps ({without} without position hold), peak {excursion:.3} m",
                        faults.label(),
                        r.degraded_steps
                    ));
                }
                if !(r.position_hold && e <= 0.01 && v <= 0.005) {
                    all = false;
                    bad.push(format!(
                        "{kind} {} from {offset:?}: error {e:.4} m, speed {v:.4} m/s, {:?}",
                        faults.label(),
                        r.position_hold_error
                    ));
                }
            }
            if all {
                held += 1;
            }
            let mut sc = scenario([0.0; 3]);
            sc.goals = vec![(0.0, [2.0, -1.0, 4.0])];
            match run(&sc, |_| {}) {
                Ok(r) => {
                    let e = r.position_error.unwrap_or(f64::INFINITY);
                    worst_move = worst_move.max(e);
                    degraded += r.degraded_steps;
                    if e > 0.05 {
                        bad.push(format!(
                            "{kind} {} move: error {e:.4} m after 20 s, {} degraded steps",
                            faults.label(),
                            r.degraded_steps
                        ));
                    }
                }
                Err(e) => {
                    worst_move = f64::INFINITY;
                    bad.push(format!("{kind} {} move: lost ({e})", faults.label()));
                }
            }
        }
        println!("| {kind} | {holdable} | {held} | {worst:.2e} | {peak:.4} | {degraded} | {worst_move:.2e} |");
    }
    println!(
        "\ndegraded (thrust, pitch or roll not delivered at some step): {}",
        degraded_cases.len()
    );
    for d in &degraded_cases {
        println!("  {d}");
    }
    println!("\nnot held or not arrived: {}", bad.len());
    for b in &bad {
        println!("  {b}");
    }
}
