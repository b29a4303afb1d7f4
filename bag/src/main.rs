//! `bag`: record, play, inspect, recover and plot rosbag2-compatible MCAP
//! bags of the multirotor, and write the example bags.

use std::{path::PathBuf, process::ExitCode};

use clap::{Parser, Subcommand};
use multirotor_bag::{examples, reader, recover, BagError};

#[derive(Parser, Debug)]
#[command(
    name = "bag",
    version,
    about = "rosbag2-compatible MCAP bags of the multirotor"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Subscribe over DDS and write an MCAP bag (like `ros2 bag record -s mcap`).
    /// Stops on SIGINT/SIGTERM and prints received vs written counts.
    Record(multirotor_bag::record::RecordArgs),
    /// Republish a bag onto DDS with its original timing (like `ros2 bag play`).
    Play(multirotor_bag::play::PlayArgs),
    /// Topics, types, counts and duration of a bag.
    Info { file: PathBuf },
    /// Rewrite the readable part of a damaged/incomplete bag into a valid file.
    Recover { input: PathBuf, output: PathBuf },
    /// PNG figures of a bag: angles, rates, position, velocity, motor speeds.
    Plot(multirotor_bag::plot::PlotArgs),
    /// Write the example bags (offline, from the closed-loop model).
    MakeExamples {
        /// Output directory.
        #[arg(short, long, default_value = "bags")]
        out: PathBuf,
        /// State, tf, pose, clock and motor_command rate (Hz).
        #[arg(long, default_value_t = 200.0)]
        rate: f64,
        /// Markers rate (Hz).
        #[arg(long, default_value_t = 50.0)]
        markers_rate: f64,
    },
}

fn run(cli: Cli) -> Result<(), BagError> {
    match cli.command {
        Command::Record(a) => multirotor_bag::record::run(a),
        Command::Play(a) => multirotor_bag::play::run(a),
        Command::Info { file } => {
            let bytes = std::fs::read(&file).map_err(|e| BagError::io(&file, e))?;
            let c = reader::read_lenient(&bytes)?;
            print!("{}", reader::info_text(&file, &c));
            if let Some(e) = &c.error {
                println!("Stopped reading: {e}");
            }
            Ok(())
        }
        Command::Recover { input, output } => {
            let r = recover::recover(&input, &output)?;
            eprintln!(
                "bag recover: {} messages on {} topics written to {}{}",
                r.messages,
                r.topics,
                output.display(),
                match (&r.stopped, r.input_complete) {
                    (Some(e), _) => format!(" (input stopped: {e})"),
                    (None, false) => " (input had no footer)".to_string(),
                    (None, true) => " (input was complete)".to_string(),
                }
            );
            Ok(())
        }
        Command::Plot(a) => multirotor_bag::plot::run(a),
        Command::MakeExamples {
            out,
            rate,
            markers_rate,
        } => {
            if !(rate.is_finite() && rate > 0.0 && markers_rate.is_finite() && markers_rate > 0.0) {
                return Err(BagError::Usage("rates must be positive".into()));
            }
            let rates = examples::Rates {
                state: rate,
                markers: markers_rate,
                ..examples::Rates::default()
            };
            for (ex, w) in examples::make_all(&out, rates)? {
                println!(
                    "{:40} {:>7} messages {:>8.1} KiB{}",
                    ex.file,
                    w.messages,
                    w.bytes as f64 / 1024.0,
                    w.stopped
                        .map(|s| format!("  (run stopped: {s})"))
                        .unwrap_or_default()
                );
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bag: {e}");
            ExitCode::FAILURE
        }
    }
}
