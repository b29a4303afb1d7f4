//! `stabilizer_node`: linearizes around the operating point of each new
//! allocation, checks controllability and applies the state feedback
//! `δu = −K δX` within the motor limits (Theorems 7, 8).
//!
//! With no subcommand it runs the ROS 2 node (see `node.rs`); `gain` is the
//! one-shot calculator of INTERFACES.md.

use stabilizer_node::node;

use clap::{Parser, Subcommand};
use multirotor_model::cli::{self, FlightArgs, FrameArgs, GainArgs};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "stabilizer_node",
    version,
    about = "State-feedback stabilizer at the operating point (Theorems 7, 8)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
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

fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args("stabilizer_node") {
        Ok(x) => x,
        Err(code) => return code,
    };
    let cli = match Cli::try_parse_from(own) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    match cli.command {
        Some(Command::Gain {
            frame,
            flight,
            gain,
            altitude_hold,
            json,
        }) => cli::report(
            cli::gain(&frame, &flight, &gain, altitude_hold),
            json,
            "stabilizer_node gain",
        ),
        None => node::main(ros),
    }
}
