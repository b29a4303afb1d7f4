//! The command line of the `allocator_node` binary: with no subcommand it
//! runs the ROS 2 node ([`crate::node`]); `solve` is the one-shot calculator.

use std::process::ExitCode;

use clap::Subcommand;
use multirotor_cli::{Calculator, FlightArgs, FrameArgs, NodeCli};
use multirotor_model::{Allocation, Allocator, Method, ModelError};
use serde_json::{json, Value};

/// The command line of `allocator_node` (`Cli::parse_args`, `Cli::clap_command`).
pub type Cli = NodeCli<Command>;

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

impl Calculator for Command {
    const BINARY: &'static str = "allocator_node";
    const ABOUT: &'static str =
        "Feed-forward allocation for a flight state and a fault set (Theorems 4-6)";

    fn label(&self) -> &'static str {
        "allocator_node solve"
    }

    fn json(&self) -> bool {
        match self {
            Command::Solve { json, .. } => *json,
        }
    }

    fn run(&self) -> Result<Value, ModelError> {
        match self {
            Command::Solve { frame, flight, .. } => solve(frame, flight),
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
        "method": a.method.map(Method::label),
        "margin": if a.is_feasible() { Some(a.margin) } else { None },
        "tilt_margin": a.tilt_margin,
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
    multirotor_cli::main::<Command>(crate::node::main)
}
