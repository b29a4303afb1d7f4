//! `plant_node`: integrates the Euler-angle state equations (Theorems 1, 2)
//! with failed motors producing nothing.
//!
//! With no subcommand it runs the ROS 2 node (see `node.rs`); `simulate` runs
//! the whole loop (allocation, feedback, plant) in one process without DDS.

use plant_node::node;

use clap::{Parser, Subcommand};
use multirotor_model::cli::{self, FlightArgs, FrameArgs, GainArgs, SimulateArgs};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "plant_node",
    version,
    about = "Multirotor plant: Euler-angle state equations (Theorems 1, 2)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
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

fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args("plant_node") {
        Ok(x) => x,
        Err(code) => return code,
    };
    let cli = match Cli::try_parse_from(own) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    match cli.command {
        Some(Command::Simulate {
            frame,
            flight,
            gain,
            sim,
            json,
        }) => cli::report(
            cli::simulate(&frame, &flight, &gain, &sim),
            json,
            "plant_node simulate",
        ),
        None => node::main(ros),
    }
}
