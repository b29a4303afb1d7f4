//! What every node's `main` does: split its own arguments from the ROS ones,
//! run the node on a tokio runtime until SIGINT/SIGTERM, and turn the outcome
//! into an exit code. [`build`] is the one place a tokio runtime is built
//! (nodes, launcher, loop benchmark, bag record and play).

use std::future::Future;
use std::process::ExitCode;
use std::time::Duration;

use tokio::runtime::Runtime;

use crate::RosArgs;

/// Split `std::env::args()` into the binary's own arguments (for clap) and the
/// ROS ones (`--ros-args …`); a malformed ROS part exits 2 with one line on stderr.
pub fn split_args(node_name: &str) -> Result<(Vec<String>, RosArgs), ExitCode> {
    RosArgs::from_env().map_err(|e| {
        eprintln!("{node_name}: {e}");
        ExitCode::from(2)
    })
}

/// The multi-thread tokio runtime every program here runs on (`workers`
/// threads, at least one; IO and timers on). The one place it is built.
pub fn build(workers: usize) -> std::io::Result<Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers.max(1))
        .enable_all()
        .build()
}

/// [`build`], with a failure said on stderr as `name: ...` and turned into
/// the exit code.
pub fn runtime(name: &str, workers: usize) -> Result<Runtime, ExitCode> {
    build(workers).map_err(|e| {
        eprintln!("{name}: cannot start the async runtime: {e}");
        ExitCode::FAILURE
    })
}

/// Run a program's async body on a `workers`-thread runtime; an error is
/// one line on stderr (`name: ...`) and exit code 1.
pub fn block_on<F, E>(name: &str, workers: usize, body: F) -> ExitCode
where
    F: Future<Output = Result<(), E>>,
    E: std::fmt::Display,
{
    let rt = match runtime(name, workers) {
        Ok(rt) => rt,
        Err(code) => return code,
    };
    match rt.block_on(body) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Run a node's async body on a two-thread tokio runtime; errors are one
/// line on stderr.
pub fn run_node<F, E>(node_name: &str, body: F) -> ExitCode
where
    F: Future<Output = Result<(), E>>,
    E: std::fmt::Display,
{
    block_on(node_name, 2, body)
}

/// A duration of `x` seconds kept within 1 µs ..= 10⁶ s, so that a huge,
/// tiny or non-finite parameter value cannot make `Duration` or
/// `tokio::time::interval` panic.
pub fn secs(x: f64) -> Duration {
    Duration::try_from_secs_f64(x.clamp(1e-6, 1e6)).unwrap_or(Duration::from_secs(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secs_is_clamped_and_never_panics() {
        assert_eq!(secs(0.25), Duration::from_millis(250));
        assert_eq!(secs(0.0), Duration::from_micros(1));
        assert_eq!(secs(-3.0), Duration::from_micros(1));
        assert_eq!(secs(1e300), Duration::from_secs(1_000_000));
        assert_eq!(secs(f64::INFINITY), Duration::from_secs(1_000_000));
        // NaN clamps to NaN, which Duration refuses: one second
        assert_eq!(secs(f64::NAN), Duration::from_secs(1));
    }
}
