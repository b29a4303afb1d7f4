//! What every node's `main` does: split its own arguments from the ROS ones,
//! run the node on a tokio runtime until SIGINT/SIGTERM, and turn the outcome
//! into an exit code.

use std::future::Future;
use std::process::ExitCode;
use std::time::Duration;

use crate::RosArgs;

/// Split `std::env::args()` into the binary's own arguments (for clap) and the
/// ROS ones (`--ros-args …`); a malformed ROS part exits 2 with one line on stderr.
pub fn split_args(node_name: &str) -> Result<(Vec<String>, RosArgs), ExitCode> {
    RosArgs::from_env().map_err(|e| {
        eprintln!("{node_name}: {e}");
        ExitCode::from(2)
    })
}

/// Run a node's async body on a two-thread tokio runtime; errors are one line on stderr.
pub fn run_node<F, E>(node_name: &str, body: F) -> ExitCode
where
    F: Future<Output = Result<(), E>>,
    E: std::fmt::Display,
{
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{node_name}: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match rt.block_on(body) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{node_name}: {e}");
            ExitCode::FAILURE
        }
    }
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
