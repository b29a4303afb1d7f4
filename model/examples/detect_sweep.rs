//! Every fault set of the thesis that the allocator can hold, its motors
//! failing one after another 1 s apart while hovering, the controller flying
//! on what the detector finds from noisy sensors (docs/detection.md):
//!
//!     cargo run --release -p multirotor_model --example detect_sweep -- [SEEDS]
//!
//! Prints, per frame, how many runs ended with the detected set equal to the
//! true one, how many had an event that left no trace (counted apart), the
//! false alarms, and the distribution of the first detection delay.

use multirotor_model::detect::DetectorConfig;
use multirotor_model::detect_flight::{fly, fly_with, MotorEvent};
use multirotor_model::{Allocator, FaultSet, FlightState, Frame, FrameKind};

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    println!("| frame | fault sets held | runs | detected = true | silent event (apart) | wrong, with a trace | false alarms | lost also when told the truth | first delay p50 / p95 / max (ms) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for kind in [FrameKind::Quad, FrameKind::Hexa, FrameKind::Octo] {
        let frame = Frame::physical(kind);
        let (mut sets, mut runs, mut ok, mut silent, mut wrong, mut alarms, mut lost) =
            (0, 0, 0, 0, 0, 0, 0);
        let mut delays = Vec::new();
        let only = std::env::var("DETECT_ONLY").ok();
        for fs in FaultSet::all_in_thesis(kind) {
            if fs.is_empty() {
                continue;
            }
            if only
                .as_ref()
                .is_some_and(|o| *o != format!("{kind} {}", fs.label()))
            {
                continue;
            }
            let held = Allocator::new(frame.clone(), fs)
                .and_then(|a| a.solve(&FlightState::hover()))
                .is_ok_and(|a| a.is_feasible());
            if !held {
                continue;
            }
            sets += 1;
            let events: Vec<MotorEvent> = fs
                .failed_motors()
                .iter()
                .enumerate()
                .map(|(i, &m)| MotorEvent {
                    t: 0.5 + i as f64,
                    motor: m,
                    fails: true,
                })
                .collect();
            let duration = 1.0 + events.len() as f64;
            for seed in 0..seeds {
                runs += 1;
                let run = match fly(
                    &frame,
                    &events,
                    DetectorConfig::default(),
                    1e-3,
                    duration,
                    seed,
                ) {
                    Ok(r) => r,
                    Err(e) => {
                        // does the controller told the truth fly it?
                        let oracle = fly_with(
                            &frame,
                            &events,
                            DetectorConfig::default(),
                            1e-3,
                            duration,
                            seed,
                            true,
                        );
                        if oracle.is_err() {
                            lost += 1;
                        } else {
                            wrong += 1;
                            eprintln!("{kind} {}: {e}", fs.label());
                        }
                        continue;
                    }
                };
                alarms += run.false_alarms;
                if let Some((t, _)) = run.declared.first() {
                    delays.push((t - 0.5) * 1e3);
                }
                if run.detected == run.truth {
                    ok += 1;
                } else if run.silent_events > 0 {
                    silent += 1;
                } else {
                    wrong += 1;
                    eprintln!("{} {}: {:?}", kind, fs.label(), run.declared);
                }
            }
        }
        delays.sort_by(f64::total_cmp);
        let q = |p: f64| {
            delays
                .get(((delays.len() as f64 - 1.0) * p) as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        println!(
            "| {kind} | {sets} | {runs} | {ok} | {silent} | {wrong} | {alarms} | {lost} | {:.0} / {:.0} / {:.0} |",
            q(0.5), q(0.95), q(1.0)
        );
    }
}
