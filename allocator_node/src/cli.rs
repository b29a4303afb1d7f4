//! The command line of the `allocator_node` binary: with no subcommand it
//! runs the ROS 2 node ([`crate::node`]); `solve` is the one-shot calculator.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use multirotor_cli::{report, FlightArgs, FrameArgs};
use multirotor_model::{Allocation, Allocator, Method, ModelError};
use serde_json::{json, Value};

/// `allocator_node [solve ...] [--ros-args ...]`.
#[derive(Debug, Parser)]
#[command(
    name = "allocator_node",
    version,
    about = "Feed-forward allocation for a flight state and a fault set (Theorems 4-6)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The one-shot calculators.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve once and print the allocation (no DDS).
    Solve {
        #[command(flatten)]
        frame: FrameArgs,
        #[command(flatten)]
        flight: FlightArgs,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

impl Command {
    /// Compute the report (no DDS, no output).
    pub fn run(&self) -> Result<Value, ModelError> {
        match self {
            Command::Solve { frame, flight, .. } => solve(frame, flight),
        }
    }

    /// Compute and print the report; the exit code.
    pub fn report(&self) -> ExitCode {
        match self {
            Command::Solve { json, .. } => report(self.run(), *json, "allocator_node solve"),
        }
    }
}

fn fault_type_label(a: &Allocation) -> &'static str {
    a.fault_type.label()
}

/// The JSON of `allocator_node solve`.
pub fn allocation_json(a: &Allocation) -> Value {
    json!({
        "frame": a.frame.name(),
        "failed_motors": a.fault_set.failed_motors(),
        "fault_type": fault_type_label(a),
        "case": if a.is_line_case() { Some("D") } else { None },
        "rpm": a.rpm(),
        "u": a.u_vec(),
        "psi_ddot": a.psi_ddot,
        "psi_dot_equilibrium": a.psi_dot_equilibrium_or_zero(),
        "method": a.method.map(|m| match m {
            Method::ThesisQ => "thesis_q",
            Method::LargestMargin => "largest_margin",
        }),
        "margin": if a.is_feasible() { Some(a.margin) } else { None },
        "condition_number": finite_or_null(a.condition_number()),
        "message": a.message,
    })
}

fn finite_or_null(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// `allocator_node solve`.
pub fn solve(frame: &FrameArgs, flight: &FlightArgs) -> Result<Value, ModelError> {
    let f = frame.frame()?;
    let faults = frame.fault_set(&f)?;
    let a = Allocator::new(f, faults)?.solve(&flight.flight_state())?;
    Ok(allocation_json(&a))
}

/// The `allocator_node` binary.
pub fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args("allocator_node") {
        Ok(x) => x,
        Err(code) => return code,
    };
    match Cli::try_parse_from(own) {
        Ok(Cli { command: Some(c) }) => c.report(),
        Ok(Cli { command: None }) => crate::node::main(ros),
        Err(e) => e.exit(),
    }
}
