//! The command line of the `stabilizer_node` binary: with no subcommand it
//! runs the ROS 2 node ([`crate::node`]); `gain` is the one-shot calculator.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use multirotor_model::{
    cli::{self, FlightArgs, FrameArgs, GainArgs},
    ModelError,
};
use serde_json::Value;

/// `stabilizer_node [gain ...] [--ros-args ...]`.
#[derive(Debug, Parser)]
#[command(
    name = "stabilizer_node",
    version,
    about = "State-feedback stabilizer at the operating point (Theorems 7, 8)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The one-shot calculators.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Compute K once and print it with the closed-loop poles (no DDS).
    Gain {
        #[command(flatten)]
        frame: FrameArgs,
        #[command(flatten)]
        flight: FlightArgs,
        #[command(flatten)]
        gain: GainArgs,
        /// Add altitude and vertical speed to the thesis's six states.
        #[arg(long)]
        altitude_hold: bool,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

impl Command {
    /// Compute the report (no DDS, no output).
    pub fn run(&self) -> Result<Value, ModelError> {
        match self {
            Command::Gain {
                frame,
                flight,
                gain,
                altitude_hold,
                ..
            } => cli::gain(frame, flight, gain, *altitude_hold),
        }
    }

    /// Compute and print the report; the exit code.
    pub fn report(&self) -> ExitCode {
        match self {
            Command::Gain { json, .. } => cli::report(self.run(), *json, "stabilizer_node gain"),
        }
    }
}

/// The `stabilizer_node` binary.
pub fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args("stabilizer_node") {
        Ok(x) => x,
        Err(code) => return code,
    };
    match Cli::try_parse_from(own) {
        Ok(Cli { command: Some(c) }) => c.report(),
        Ok(Cli { command: None }) => crate::node::main(ros),
        Err(e) => e.exit(),
    }
}
