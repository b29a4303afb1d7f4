//! `allocator_node`: the remaining-motor speed vector for the commanded flight
//! state and the current fault set (Theorems 4, 5, 6).
//!
//! With no subcommand it runs the ROS 2 node (see `node.rs`); `solve` is the
//! one-shot calculator of INTERFACES.md.

use allocator_node::node;

use clap::{Parser, Subcommand};
use multirotor_model::cli::{self, FlightArgs, FrameArgs};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "allocator_node",
    version,
    about = "Feed-forward allocation for a flight state and a fault set (Theorems 4-6)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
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

fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args("allocator_node") {
        Ok(x) => x,
        Err(code) => return code,
    };
    let cli = match Cli::try_parse_from(own) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    match cli.command {
        Some(Command::Solve {
            frame,
            flight,
            json,
        }) => cli::report(cli::solve(&frame, &flight), json, "allocator_node solve"),
        None => node::main(ros),
    }
}
