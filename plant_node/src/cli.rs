//! The command line of the `plant_node` binary: with no subcommand it runs
//! the ROS 2 node ([`crate::node`]); `simulate` runs the whole loop
//! (allocation, feedback, plant) in one process without DDS.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use multirotor_model::{
    cli::{self, FlightArgs, FrameArgs, GainArgs, SimulateArgs},
    ModelError,
};
use serde_json::Value;

/// `plant_node [simulate ...] [--ros-args ...]`.
#[derive(Debug, Parser)]
#[command(
    name = "plant_node",
    version,
    about = "Multirotor plant: Euler-angle state equations (Theorems 1, 2)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The one-shot calculators.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Integrate the whole loop in one process and print the final state (no DDS).
    Simulate {
        #[command(flatten)]
        frame: FrameArgs,
        #[command(flatten)]
        flight: FlightArgs,
        #[command(flatten)]
        gain: GainArgs,
        #[command(flatten)]
        sim: SimulateArgs,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

impl Command {
    /// Compute the report (no DDS, no output).
    pub fn run(&self) -> Result<Value, ModelError> {
        match self {
            Command::Simulate {
                frame,
                flight,
                gain,
                sim,
                ..
            } => cli::simulate(frame, flight, gain, sim),
        }
    }

    /// Compute and print the report; the exit code.
    pub fn report(&self) -> ExitCode {
        match self {
            Command::Simulate { json, .. } => cli::report(self.run(), *json, "plant_node simulate"),
        }
    }
}

/// The `plant_node` binary.
pub fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args("plant_node") {
        Ok(x) => x,
        Err(code) => return code,
    };
    match Cli::try_parse_from(own) {
        Ok(Cli { command: Some(c) }) => c.report(),
        Ok(Cli { command: None }) => crate::node::main(ros),
        Err(e) => e.exit(),
    }
}
