//! `loop_bench`: how fast the closed loop runs over DDS.
//!
//! Runs `plant_node` (`mode:=lockstep`), `allocator_node` and
//! `stabilizer_node` with `bag record` recording every topic of the system,
//! for `--steps` control steps after `--warmup` steps, in two
//! configurations, alternating when `--repeat` > 1:
//!
//! - **three processes**: the release binaries next to this one, as the
//!   main job starts them (each on its own two-thread tokio runtime);
//! - **one process**: the same three nodes as three tasks on one tokio
//!   runtime (`--workers` threads) of a child `loop_bench one-process`,
//!   each with its own DDS participant, talking over DDS loopback.
//!
//! An observer in this process (its own participant) subscribes to `state`
//! and `motor_command` and measures, over the window of `--steps` steps:
//!
//! - **control steps/s**: steps per wall second between the first and the
//!   last state of the window, from the plant's DDS source timestamps;
//! - **state→command latency**: for each step, the source timestamp of the
//!   `motor_command` minus that of the `state` with the same header stamp,
//!   i.e. from the plant's `publish(state)` to the stabilizer's
//!   `publish(motor_command)`: the plant's write, the loopback hop, the
//!   stabilizer's DDS reader, its tokio wake-ups and the feedback law. It
//!   does not depend on when the observer itself gets the messages;
//! - **control step**: from one state's publication to the next one's,
//!   i.e. the latency above plus the command's way back, the plant taking it
//!   and the RK4 steps of one control period (its mean is 1/(steps/s));
//! - **recorder messages/s**: messages in the bag whose log time (the
//!   recorder's receive time) falls within the window, per wall second,
//!   and the recorder's own received/written/dropped counts for the run;
//! - **CPU**: utime + stime from `/proc/PID/stat` over the window divided
//!   by its wall time (1.0 = one core), per process, and per thread name
//!   for the one-process node.
//!
//! - **ping-pong ceiling** (`--pingpong`, default 20,000 round trips): a
//!   plain RustDDS ping-pong of a state-sized message with a child process
//!   ([`pingpong`]), in the same session; the loop's steps/s are also given
//!   as a ratio to its round trips/s (`--json`: `pingpong.round_trips_per_s`,
//!   `pingpong.p99_us`, `pingpong.loop_ratio`).
//!
//! - **CPU placement** (`--cpu-placement`, default `split`): the plant and
//!   the stabilizer on one CPU, the allocator, the recorder and the observer
//!   on the others ([`placement`]); `free` leaves it to the scheduler.
//!
//! Every run uses its own `ROS_DOMAIN_ID` (`--domain-base` + run index) so
//! that participants of one run never meet those of another. Must run
//! inside `scripts/netns`; `scripts/bench_loop.sh` builds and runs it there.

mod config;
mod cpu;
mod measure;
mod one_process;
mod pingpong;
mod placement;
mod report;
mod run;
mod stats;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use multirotor_model::FrameKind;

use config::BenchArgs;

#[derive(Parser, Debug)]
#[command(
    name = "loop_bench",
    version,
    about = "Speed of the lockstep loop over DDS: the three nodes as three processes and as one process, \
             with the recorder (run inside scripts/netns)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    bench: BenchArgs,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// Run plant_node (lockstep), allocator_node and stabilizer_node in this
    /// one process until SIGINT/SIGTERM (the benchmark starts it).
    #[command(hide = true)]
    OneProcess {
        #[arg(long, default_value = "hexa")]
        frame: FrameKind,
        #[arg(long, default_value_t = 2)]
        workers: usize,
    },
    /// Answer the ping-pong (the benchmark starts it).
    #[command(hide = true)]
    Pong {
        #[arg(long)]
        domain: u16,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(code) = multirotor_procs::require_netns(
        "loop_bench",
        "run scripts/bench_loop.sh or scripts/netns target/release/loop_bench",
    ) {
        return code;
    }
    match cli.command {
        Some(Sub::OneProcess { frame, workers }) => one_process::one_process(frame, workers),
        Some(Sub::Pong { domain }) => pingpong::pong(domain),
        None => {
            let placement = match placement::Placement::choose(cli.bench.cpu_placement) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("loop_bench: {e}");
                    return ExitCode::FAILURE;
                }
            };
            // this process (the observer, its runtime) on the instruments'
            // CPUs, before any thread starts: they all inherit it
            if let Some(set) = placement.other_cpus() {
                if let Err(e) = set.apply_to_this_thread() {
                    eprintln!("loop_bench: cannot move to CPU {set}: {e}");
                    return ExitCode::FAILURE;
                }
            }
            multirotor_ros::runtime::block_on("loop_bench", 2, run::bench(cli.bench, placement))
        }
    }
}
