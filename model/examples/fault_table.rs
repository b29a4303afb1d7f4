//! The 300 fault sets of the thesis (quad n ≤ 2, hexa n ≤ 3, octo n ≤ 6) in
//! the physical model (drag, 30 ms motor lag, ground): how each one is
//! flown (docs/physics.md). A flight of 15 s from a 0.01 rad pitch checks
//! the verdict: held (tilt < 1e-3 rad) or, where the stabilizer cannot
//! hold, landed (touchdown ≤ 0.5 m/s, tilt < 0.1 rad).
//!
//! Then the evidence of the operating-point search ([`multirotor_model::tilt_margin`])
//! for every set flown at tilt margin 0: the best margin over the static
//! points keeping yaw and giving it up, the dimension of the null space of
//! the rows each keeps, and the motors at u_min at every static point.
//!
//! `cargo run --release -p multirotor_model --example fault_table`

use multirotor_model::allocation::rank_of_rows;
use multirotor_model::scenario::{cannot_hold, run, stabilizer_for, Scenario, StabilizerConfig};
use multirotor_model::{
    Allocation, Allocator, Dynamics, FaultSet, FaultType, FlightState, Frame, FrameKind, Method,
    RowSet,
};

/// The search's evidence for a set flown at margin 0.
fn evidence(kind: FrameKind, faults: FaultSet, a: &Allocation) -> String {
    let frame = Frame::physical(kind);
    let al = Allocator::new(frame.clone(), faults).unwrap();
    let (rows, b) = al.physical_rows(&FlightState::hover()).unwrap();
    let ops = al.operating_points(&rows, b);
    let rem = faults.remaining_motors();
    let mut out = Vec::new();
    for (keeps_yaw, which, name) in [
        (true, &[0usize, 1, 2, 3][..], "keeping yaw"),
        (false, &[1, 2, 3][..], "giving up yaw"),
    ] {
        let null = rem.len() - rank_of_rows(&rows, which);
        let best = ops.best(keeps_yaw);
        let pinned: Vec<String> = rem
            .iter()
            .filter(|&&j| {
                ops.input_range(j, keeps_yaw)
                    .is_some_and(|(_, hi)| hi <= frame.params().u_min + 1e-6 * frame.params().u_max)
            })
            .map(|j| (j + 1).to_string())
            .collect();
        out.push(match best {
            None => format!("{name}: no static point (null space {null})"),
            Some(m) => format!(
                "{name}: best margin {:.1e} rad/s², null space {null}, at u_min at every point: [{}]",
                m.margin.max(0.0),
                pinned.join(", ")
            ),
        });
    }
    format!(
        "{kind} {} ({}): {}",
        faults.label(),
        match a.method {
            Some(Method::TiltMargin) => "moved",
            _ if a.rows == Some(RowSet::All) => "type I",
            _ => "type II",
        },
        out.join("; ")
    )
}

fn main() {
    let mut bad = Vec::new();
    let mut lands = Vec::new();
    let mut moved_list = Vec::new();
    let mut zero = Vec::new();
    let mut totals = [0usize; 7];
    println!("| frame | held at the thesis's operating point | moved to a margin point (margin > 0) | moved to a spinning point (margin 0, infeasible before) | held spinning at ψ̇* | cannot hold → lands | infeasible | no law |");
    println!("|---|---|---|---|---|---|---|---|");
    for kind in FrameKind::ALL {
        // held, moved, moved at margin 0, spinning, landing, infeasible, no law
        let mut n = [0usize; 7];
        for faults in FaultSet::all_in_thesis(kind) {
            let frame = Frame::physical(kind);
            let a = Allocator::new(frame.clone(), faults)
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            if a.fault_type == FaultType::Infeasible {
                n[5] += 1;
                continue;
            }
            let d = Dynamics::new(frame.clone(), faults).unwrap();
            let law = match stabilizer_for(&d, &a, &StabilizerConfig::default()) {
                Ok(l) => l,
                Err(e) => {
                    n[6] += 1;
                    bad.push(format!("{kind} {}: no law ({e})", faults.label()));
                    continue;
                }
            };
            let moved = a.method == Some(Method::TiltMargin);
            let verdict = if moved {
                moved_list.push(format!(
                    "{kind} {} (margin {:.1} rad/s², ψ̇* {:.3} rad/s)",
                    faults.label(),
                    a.tilt_margin,
                    a.psi_dot_equilibrium_or_zero()
                ));
                n[if a.tilt_margin > 0.0 { 1 } else { 2 }] += 1;
                "moved"
            } else if law.op.is_spinning() {
                n[3] += 1;
                "spin"
            } else if cannot_hold(&law) {
                n[4] += 1;
                lands.push(format!("{kind} {}", faults.label()));
                "land"
            } else {
                n[0] += 1;
                "hold"
            };
            if a.tilt_margin == 0.0 {
                zero.push(evidence(kind, faults, &a));
            }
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
        println!(
            "| {kind} ({}) | {} | {} | {} | {} | {} | {} | {} |",
            n.iter().sum::<usize>(),
            n[0],
            n[1],
            n[2],
            n[3],
            n[4],
            n[5],
            n[6]
        );
        for (t, v) in totals.iter_mut().zip(n) {
            *t += v;
        }
    }
    println!(
        "| all {} | {} | {} | {} | {} | {} | {} | {} |",
        totals.iter().sum::<usize>(),
        totals[0],
        totals[1],
        totals[2],
        totals[3],
        totals[4],
        totals[5],
        totals[6]
    );
    println!("\nmoved to the point with the largest tilt margin:");
    for m in &moved_list {
        println!("  {m}");
    }
    println!("\ncannot hold, land: {}", lands.join(", "));
    println!("\nflown at tilt margin 0, the search's evidence:");
    for z in &zero {
        println!("  {z}");
    }
    println!(
        "\nflights that did not do what their verdict says: {}",
        bad.len()
    );
    for b in bad {
        println!("  {b}");
    }
}
