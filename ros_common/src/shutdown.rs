//! SIGINT / SIGTERM.

use tokio::signal::unix::{signal, Signal as UnixSignal, SignalKind};

use crate::error::RosError;

/// Which signal asked us to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT (Ctrl-C).
    Interrupt,
    /// SIGTERM (`kill`, `ros2 launch` shutting down).
    Terminate,
}

/// Listens for SIGINT and SIGTERM from the moment it is created, so that a
/// signal arriving while the node is busy is not lost. Create it early, then
/// `tokio::select!` on [`Shutdown::recv`] (cancel-safe) in the main loop.
pub struct Shutdown {
    int: UnixSignal,
    term: UnixSignal,
}

impl Shutdown {
    /// Install the handlers (needs a tokio runtime).
    pub fn new() -> Result<Shutdown, RosError> {
        Ok(Shutdown {
            int: signal(SignalKind::interrupt()).map_err(RosError::Signal)?,
            term: signal(SignalKind::terminate()).map_err(RosError::Signal)?,
        })
    }

    /// Wait for the next SIGINT or SIGTERM.
    pub async fn recv(&mut self) -> Signal {
        tokio::select! {
            _ = self.int.recv() => Signal::Interrupt,
            _ = self.term.recv() => Signal::Terminate,
        }
    }
}
