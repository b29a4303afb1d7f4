//! `plant_node sweep --effectiveness-grid STEP` (docs/partial_faults.md,
//! "How much loss each vehicle tolerates"): every fault set the map holds,
//! each remaining motor degraded to η = STEP, 2 STEP, … below 1 (known to
//! the controller from the start), flown as the map flies; each flight
//! compared with the tolerance bounds ([`multirotor_model::tolerance`]):
//! held keeping yaw above the type I bound, held below it but above the held
//! bound, not held below that. One CSV row per flight.

use std::fmt::Write as _;

use multirotor_model::sweep::{self, Disturbance, Flight, SweepConfig};
use multirotor_model::tolerance::{held_sets, smallest_effectiveness, Level};
use multirotor_model::{FaultType, ModelError, PartialFaults};
use serde_json::{json, Value};

use super::{bad, fly_all, Flown, SweepArgs};

/// Most flights a grid may ask for; more is refused with the count.
pub const MAX_GRID_FLIGHTS: usize = 20_000;

struct Job {
    flight: Flight,
    motor: u8,
    eta: f64,
    type_i: Option<f64>,
    held: Option<f64>,
}

fn expected(eta: f64, type_i: Option<f64>, held: Option<f64>) -> Level {
    if type_i.is_some_and(|b| eta >= b) {
        Level::TypeI
    } else if held.is_some_and(|b| eta >= b) {
        Level::Held
    } else {
        Level::NotHeld
    }
}

fn level_name(l: Level) -> &'static str {
    match l {
        Level::TypeI => "type_i",
        Level::Held => "held",
        Level::NotHeld => "not_held",
    }
}

/// Fly the grid and write its CSV; the summary.
pub fn run(a: &SweepArgs, step: f64) -> Result<Value, ModelError> {
    if !(step.is_finite() && step > 0.0 && step <= 0.5) {
        return Err(bad(
            "effectiveness-grid",
            format!("the step must be in (0, 0.5], got {step}"),
        ));
    }
    let cfg: SweepConfig = a.config()?;
    let frames = a.frames()?;
    let grid: Vec<f64> = (1..)
        .map(|k| k as f64 * step)
        .take_while(|&e| e < 1.0 - 1e-9)
        .collect();
    // the held sets of each frame and their remaining motors
    let mut cells = Vec::new();
    for (frame, sets) in &frames {
        for f in held_sets(frame, sets.clone(), &cfg) {
            for j in f.remaining_motors() {
                cells.push((frame.clone(), f, j));
            }
        }
    }
    let count = cells.len() * grid.len();
    if count > MAX_GRID_FLIGHTS {
        return Err(bad(
            "effectiveness-grid",
            format!(
                "{} held fault sets × motors and {} values of η make {count} flights, more than {MAX_GRID_FLIGHTS}: take a larger step or fewer sets (--frame, --failed)",
                cells.len(),
                grid.len()
            ),
        ));
    }
    let threads = a.threads()?;
    // the bounds of each cell (two bisections), then the flights
    let Flown { rows: bounds, .. } = fly_all(&cells, threads, "bounds", "cells", |(fr, f, j)| {
        let b = |l| smallest_effectiveness(fr, *f, *j, l, 1e-3, &cfg);
        (b(Level::TypeI), b(Level::Held))
    })?;
    let mut jobs = Vec::with_capacity(count);
    for ((frame, f, j), (ti, he)) in cells.iter().zip(bounds) {
        let (ti, he) = (ti?, he?);
        for &eta in &grid {
            let partial = PartialFaults::new(frame, f, &[(*j as u32 + 1, eta)], &[])?;
            jobs.push(Job {
                flight: Flight {
                    index: jobs.len(),
                    frame: frame.clone(),
                    fault_set: *f,
                    disturbance: Disturbance::PitchUp,
                    partial,
                },
                motor: *j as u8 + 1,
                eta,
                type_i: ti,
                held: he,
            });
        }
    }
    let total = jobs.len();
    let Flown { rows, wall, .. } = fly_all(&jobs, threads, "effectiveness grid", "flights", |j| {
        sweep::fly(&j.flight, total, &cfg)
    })?;
    let mut csv = String::from(
        "vehicle,failed,motor,effectiveness,bound_type_i,bound_held,expected,outcome,fault_type,agrees\n",
    );
    let mut agree = 0;
    let mut disagreements = Vec::new();
    for (j, r) in jobs.iter().zip(&rows) {
        let got = match r.outcome {
            o if o.is_held() && r.fault_type == FaultType::TypeI.label() => Level::TypeI,
            o if o.is_held() => Level::Held,
            _ => Level::NotHeld,
        };
        let want = expected(j.eta, j.type_i, j.held);
        let ok = got == want;
        agree += usize::from(ok);
        if !ok && disagreements.len() < 20 {
            disagreements.push(json!({
                "vehicle": r.frame, "failed": j.flight.fault_set.label(), "motor": j.motor,
                "effectiveness": j.eta, "expected": level_name(want), "outcome": r.outcome.name(),
            }));
        }
        let bound = |b: Option<f64>| b.map_or(String::new(), |v| format!("{v:.4}"));
        let _ = writeln!(
            csv,
            "{},\"{}\",{},{:.4},{},{},{},{},{},{}",
            r.frame,
            j.flight.fault_set.label(),
            j.motor,
            j.eta,
            bound(j.type_i),
            bound(j.held),
            level_name(want),
            r.outcome.name(),
            r.fault_type,
            ok
        );
    }
    std::fs::write(&a.output, csv)
        .map_err(|e| bad("output", format!("{}: {e}", a.output.display())))?;
    Ok(json!({
        "csv": a.output.display().to_string(),
        "cells": cells.len(),
        "effectiveness_values": grid.len(),
        "flights": total,
        "as_the_bounds_say": agree,
        "disagreements": disagreements,
        "wall_s": wall,
        "threads": threads,
    }))
}
