//! The command line of the `detector_node` binary: with no subcommand it runs
//! the ROS 2 node ([`crate::node`]); `sweep` flies the detection sweep offline.

use std::process::ExitCode;

use clap::Subcommand;
use multirotor_cli::{Calculator, NodeCli};
use multirotor_model::{FrameKind, ModelError};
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

/// One frame of the sweep ([`multirotor_model::detect_flight::sweep`]) as JSON.
pub fn sweep(kind: FrameKind, seeds: u64, every: usize) -> Result<Value, ModelError> {
    let t = multirotor_model::detect_flight::sweep(kind, seeds, every);
    Ok(json!({
        "frame": kind.name(),
        "fault_sets": t.fault_sets,
        "runs": t.runs,
        "detected_equals_true": t.detected_equals_true,
        "silent": t.silent,
        "wrong": t.wrong,
        "wrong_sets": t.wrong_sets,
        "false_alarms": t.false_alarms,
        "lost_also_with_truth": t.lost_also_with_truth,
        "first_delay_ms": {
            "p50": t.delay_quantile(0.5),
            "p95": t.delay_quantile(0.95),
            "max": t.delay_quantile(1.0),
        },
    }))
}

/// The `detector_node` binary.
pub fn main() -> ExitCode {
    multirotor_cli::main::<Command>(crate::node::main)
}
