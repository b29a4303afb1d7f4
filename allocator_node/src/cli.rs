//! The command line of the `allocator_node` binary: with no subcommand it
//! runs the ROS 2 node ([`crate::node`]); `solve` is the one-shot calculator.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use multirotor_model::{
    cli::{self, FlightArgs, FrameArgs},
    ModelError,
};
use serde_json::Value;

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
            Command::Solve { frame, flight, .. } => cli::solve(frame, flight),
        }
    }

    /// Compute and print the report; the exit code.
    pub fn report(&self) -> ExitCode {
        match self {
            Command::Solve { json, .. } => cli::report(self.run(), *json, "allocator_node solve"),
        }
    }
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
