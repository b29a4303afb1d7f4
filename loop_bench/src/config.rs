//! What to measure: the benchmark's options and the two configurations.

use std::path::PathBuf;

use clap::ValueEnum;
use multirotor_model::FrameKind;
use multirotor_ros::sched::CpuPriority;

use crate::placement::PlacementChoice;

#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Control steps measured per run (after the warm-up).
    #[arg(long, default_value_t = 20_000)]
    pub steps: u64,
    /// Control steps after the first motor command before measuring.
    #[arg(long, default_value_t = 1_000)]
    pub warmup: u64,
    /// Runs of each configuration, alternating; the table shows the best run and the spread.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// quad, hexa or octo.
    #[arg(long, default_value = "hexa")]
    pub frame: FrameKind,
    /// Worker threads of the one-process configuration's tokio runtime (each node binary has 2).
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Only this configuration.
    #[arg(long, value_enum)]
    pub only: Option<Config>,
    /// Without `bag record`.
    #[arg(long)]
    pub no_record: bool,
    /// ROS_DOMAIN_ID of the first run; run i uses this + i.
    #[arg(long, default_value_t = 40)]
    pub domain_base: u16,
    /// Where the nodes' and the recorder's logs go (default: a new folder under the temp dir).
    #[arg(long, value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    /// Keep the recorded bags in the log folder.
    #[arg(long)]
    pub keep_bags: bool,
    /// Write every run's state→command latencies (CSV: step index, µs) to
    /// `DIR/<config>-<domain>.csv`, to look at the tail.
    #[arg(long, value_name = "DIR")]
    pub dump_latencies: Option<PathBuf>,
    /// Print the results as JSON on stdout (the table goes to stderr).
    #[arg(long)]
    pub json: bool,
    /// Round trips of the plain-RustDDS ping-pong ceiling (0 = none).
    #[arg(long, default_value_t = 20_000)]
    pub pingpong: u64,
    /// Before each run, wait until the 1-minute load average is at most this
    /// (0 = do not wait).
    #[arg(long, default_value_t = 0.3)]
    pub idle_load: f64,
    /// The longest wait for `--idle-load` (s).
    #[arg(long, default_value_t = 240.0)]
    pub idle_wait: f64,
    /// CPU priority of the recorder's DDS threads (`bag record --cpu-priority`;
    /// the default is bag record's own).
    #[arg(long, default_value_t = CpuPriority::Background)]
    pub recorder_priority: CpuPriority,
    /// CPU priority of the recorder's writer thread (`bag record
    /// --writer-priority`; the default is bag record's own).
    #[arg(long, default_value_t = CpuPriority::Background)]
    pub recorder_writer_priority: CpuPriority,
    /// Which CPUs the processes run on: `split` keeps the plant and the
    /// stabilizer on one CPU and the allocator, the recorder and the
    /// observer on the others (src/placement.rs says why); `free` sets no
    /// affinity.
    #[arg(long, value_enum, default_value_t = PlacementChoice::Split)]
    pub cpu_placement: PlacementChoice,
    /// CPU priority of the observer's DDS participant, the benchmark's own
    /// instrument (its readers are reliable: lowered, it may hold the nodes'
    /// writers on a busy machine).
    #[arg(long, default_value_t = CpuPriority::Normal)]
    pub observer_priority: CpuPriority,
    /// How often (ms) the recorder's DDS thread takes what has arrived
    /// (`bag record --poll-interval`; the default is bag record's own; 0:
    /// woken for every datagram, as before 2026-12-21).
    #[arg(long, default_value_t = 1.0, value_name = "MS")]
    pub recorder_poll_interval: f64,
    /// The same for the observer's participant (0: woken for every datagram).
    #[arg(long, default_value_t = 1.0, value_name = "MS")]
    pub observer_poll_interval: f64,
    /// Also run every configuration secured (SROS2, `Enforce`, each
    /// participant under its own enclave of a keystore made in the log
    /// folder, docs/security.md), each secured run right after its
    /// unsecured one; the table adds secured steps/s and their ratio to the
    /// unsecured ones of the same session.
    #[arg(long)]
    pub secure: bool,
}

/// How the three nodes are run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Config {
    /// Three processes: the node binaries.
    Separate,
    /// One process: three tokio tasks, three participants.
    OneProcess,
}

impl Config {
    pub fn label(self) -> &'static str {
        match self {
            Config::Separate => "three processes",
            Config::OneProcess => "one process",
        }
    }
    pub fn key(self) -> &'static str {
        match self {
            Config::Separate => "separate",
            Config::OneProcess => "one_process",
        }
    }
}

#[cfg(test)]
impl BenchArgs {
    /// The defaults, as the command line gives them.
    pub fn parse_for_test() -> BenchArgs {
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            bench: BenchArgs,
        }
        <Cli as clap::Parser>::parse_from(["loop_bench"]).bench
    }
}
