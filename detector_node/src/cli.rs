//! The command line of the `detector_node` binary: with no subcommand it runs
//! the ROS 2 node ([`crate::node`]); `sweep` flies the detection sweep offline.

use std::process::ExitCode;

use clap::Subcommand;
use multirotor_cli::{Calculator, NodeCli};
use multirotor_model::detect::DetectorConfig;
use multirotor_model::detect_flight::{fly_with, MotorEvent};
use multirotor_model::{Allocator, FaultSet, FlightState, Frame, FrameKind, ModelError};
use serde_json::{json, Value};

/// The command line of `detector_node`.
pub type Cli = NodeCli<Command>;

/// The offline calculators.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Every thesis fault set the allocator can hold, its motors failing one
    /// after another 1 s apart in hover, the controller on what the detector
    /// finds from noisy sensors (no DDS).
    Sweep {
        /// quad, hexa or octo; all three when omitted.
        #[arg(long)]
        frame: Option<FrameKind>,
        /// Seeded runs per fault set.
        #[arg(long, default_value_t = 1)]
        seeds: u64,
        /// Only every K-th fault set (a quick shard).
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

impl Calculator for Command {
    const BINARY: &'static str = "detector_node";
    const ABOUT: &'static str =
        "Detects failed motors from the state estimate, the IMU and the motor commands";

    fn label(&self) -> &'static str {
        "detector_node sweep"
    }

    fn json(&self) -> bool {
        match self {
            Command::Sweep { json, .. } => *json,
        }
    }

    fn run(&self) -> Result<Value, ModelError> {
        match self {
            Command::Sweep {
                frame,
                seeds,
                every,
                ..
            } => {
                let kinds = match frame {
                    Some(k) => vec![*k],
                    None => vec![FrameKind::Quad, FrameKind::Hexa, FrameKind::Octo],
                };
                let rows: Result<Vec<Value>, ModelError> = kinds
                    .into_iter()
                    .map(|k| sweep(k, *seeds, (*every).max(1)))
                    .collect();
                Ok(json!({ "frames": rows? }))
            }
        }
    }
}

/// One frame of the sweep: counts and the first-detection delays.
pub fn sweep(kind: FrameKind, seeds: u64, every: usize) -> Result<Value, ModelError> {
    let frame = Frame::physical(kind);
    let cfg = DetectorConfig::default();
    let (mut sets, mut runs, mut ok, mut silent, mut wrong, mut alarms, mut lost) =
        (0, 0, 0, 0, 0, 0, 0);
    let mut delays = Vec::new();
    let mut wrong_sets = Vec::new();
    let held: Vec<FaultSet> = FaultSet::all_in_thesis(kind)
        .into_iter()
        .filter(|fs| !fs.is_empty())
        .filter(|fs| {
            Allocator::new(frame.clone(), *fs)
                .and_then(|a| a.solve(&FlightState::hover()))
                .is_ok_and(|a| a.is_feasible())
        })
        .step_by(every)
        .collect();
    for fs in held {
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
            match fly_with(&frame, &events, cfg, 1e-3, duration, seed, false) {
                Ok(run) => {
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
                        wrong_sets.push(fs.label());
                    }
                }
                // the sequence is not flyable even with the truth told at once
                Err(_) if fly_with(&frame, &events, cfg, 1e-3, duration, seed, true).is_err() => {
                    lost += 1
                }
                Err(_) => {
                    wrong += 1;
                    wrong_sets.push(fs.label());
                }
            }
        }
    }
    delays.sort_by(f64::total_cmp);
    let q = |p: f64| {
        delays
            .get(((delays.len().max(1) - 1) as f64 * p) as usize)
            .copied()
    };
    Ok(json!({
        "frame": kind.name(),
        "fault_sets": sets,
        "runs": runs,
        "detected_equals_true": ok,
        "silent": silent,
        "wrong": wrong,
        "wrong_sets": wrong_sets,
        "false_alarms": alarms,
        "lost_also_with_truth": lost,
        "first_delay_ms": { "p50": q(0.5), "p95": q(0.95), "max": q(1.0) },
    }))
}

/// The `detector_node` binary.
pub fn main() -> ExitCode {
    multirotor_cli::main::<Command>(crate::node::main)
}
