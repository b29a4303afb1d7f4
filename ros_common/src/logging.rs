//! Logging: the `log` macros (`log::info!` ...) go to stderr in the ROS 2
//! console format and, once a node exists, to `/rosout`.
//!
//! Messages from RustDDS and ros2-client themselves are off unless
//! `--enable-external-lib-logs` (RustDDS warns and errs about benign events
//! all the time: routes not yet confirmed at start-up, multicast on a
//! loopback-only interface, readers removed at shutdown), and never go to
//! `/rosout` (that would recurse through DDS).

use std::{
    io::Write as _,
    sync::{Arc, Mutex, OnceLock},
};

use log::{Level, LevelFilter, Log, Metadata, Record};
use ros2_client::{log::LogLevel, rosout::RosoutRaw, NodeLoggingHandle};

struct State {
    node_name: String,
    level: LevelFilter,
    external_level: LevelFilter,
    stderr: bool,
    rosout: Option<Arc<NodeLoggingHandle>>,
}

struct RosLogger {
    state: Mutex<State>,
}

static LOGGER: OnceLock<RosLogger> = OnceLock::new();

/// Targets of the DDS stack's own messages. `tracing`: the records of span
/// entries and exits that `tracing`'s `log` feature makes (the Foxglove SDK
/// turns it on); ros2-client enters a span `rosout_raw` for every `/rosout`
/// message, which would otherwise go to `/rosout` again, for ever.
fn is_external(target: &str) -> bool {
    [
        "rustdds",
        "ros2_client",
        "mio",
        "cdr_encoding",
        "speedy",
        "tracing",
    ]
    .iter()
    .any(|p| target.starts_with(p))
}

impl RosLogger {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        match self.state.lock() {
            Ok(s) => s,
            Err(poisoned) => poisoned.into_inner(),
        }
    }
}

fn severity(level: Level) -> &'static str {
    match level {
        Level::Error => "ERROR",
        Level::Warn => "WARN",
        Level::Info => "INFO",
        Level::Debug | Level::Trace => "DEBUG",
    }
}

impl Log for RosLogger {
    fn enabled(&self, m: &Metadata) -> bool {
        let s = self.lock();
        if is_external(m.target()) {
            m.level() <= s.external_level
        } else {
            m.level() <= s.level
        }
    }

    fn log(&self, record: &Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let external = is_external(record.target());
        // Copy what is needed and release the lock before writing: a DDS
        // write to /rosout may itself log.
        let (name, stderr, rosout) = {
            let s = self.lock();
            (
                s.node_name.clone(),
                s.stderr,
                if external { None } else { s.rosout.clone() },
            )
        };
        let msg = record.args().to_string();
        if stderr {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap_or_default();
            let who = if external {
                format!("{name}] [{}", record.target())
            } else {
                name.clone()
            };
            let _ = writeln!(
                std::io::stderr().lock(),
                "[{}] [{}.{:09}] [{who}]: {msg}",
                severity(record.level()),
                now.as_secs(),
                now.subsec_nanos(),
            );
        }
        if let Some(handle) = rosout {
            let level = match record.level() {
                Level::Error => LogLevel::Error,
                Level::Warn => LogLevel::Warn,
                Level::Info => LogLevel::Info,
                Level::Debug | Level::Trace => LogLevel::Debug,
            };
            handle.rosout_raw(
                ros2_client::builtin_interfaces::Time::now(),
                level,
                &name,
                &msg,
                record.file().unwrap_or(""),
                record.module_path().unwrap_or(""),
                record.line().unwrap_or(0),
            );
        }
    }

    fn flush(&self) {
        let _ = std::io::stderr().flush();
    }
}

/// Logging settings.
#[derive(Debug, Clone)]
pub struct LogConfig {
    /// The name shown in each line and used on `/rosout`.
    pub node_name: String,
    /// Level for the node's own messages (default info).
    pub level: LevelFilter,
    /// Level for RustDDS / ros2-client messages (default off).
    pub external_level: LevelFilter,
    /// Write to stderr.
    pub stderr: bool,
}

impl LogConfig {
    /// Defaults for `node_name`: info, DDS stack off, stderr on.
    pub fn new(node_name: &str) -> Self {
        LogConfig {
            node_name: node_name.to_string(),
            level: LevelFilter::Info,
            external_level: LevelFilter::Off,
            stderr: true,
        }
    }
}

/// Install the logger (the first call installs it; later calls update the
/// settings, e.g. when a process creates several nodes). Returns false if
/// another logger was installed by someone else.
pub fn init(config: &LogConfig) -> bool {
    let mut installed_here = false;
    let logger = LOGGER.get_or_init(|| {
        installed_here = true;
        RosLogger {
            state: Mutex::new(State {
                node_name: config.node_name.clone(),
                level: config.level,
                external_level: config.external_level,
                stderr: config.stderr,
                rosout: None,
            }),
        }
    });
    if installed_here && log::set_logger(logger).is_err() {
        return false;
    }
    {
        let mut s = logger.lock();
        s.node_name = config.node_name.clone();
        s.level = config.level;
        s.external_level = config.external_level;
        s.stderr = config.stderr;
    }
    log::set_max_level(config.level.max(config.external_level));
    true
}

/// Send the node's messages to `/rosout` through `handle` as well.
pub(crate) fn attach_rosout(handle: Option<NodeLoggingHandle>) {
    if let Some(logger) = LOGGER.get() {
        logger.lock().rosout = handle.map(Arc::new);
    }
}

/// Logs a status line only when it changes, so a loop running at hundreds of
/// hertz can report its state every iteration without flooding the log.
#[derive(Debug, Default, Clone)]
pub struct StatusLog {
    last: Option<(Level, String)>,
}

impl StatusLog {
    /// A status log that has reported nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Log `text` at `level` if it differs from the last report; returns
    /// whether it was logged.
    pub fn report(&mut self, level: Level, text: impl Into<String>) -> bool {
        let text = text.into();
        if self
            .last
            .as_ref()
            .is_some_and(|(l, t)| *l == level && *t == text)
        {
            return false;
        }
        log::log!(level, "{text}");
        self.last = Some((level, text));
        true
    }

    /// The last reported text.
    pub fn last(&self) -> Option<&str> {
        self.last.as_ref().map(|(_, t)| t.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_log_reports_changes_only() {
        let mut s = StatusLog::new();
        assert!(s.report(Level::Info, "ok"));
        assert!(!s.report(Level::Info, "ok"));
        assert!(s.report(Level::Warn, "ok"));
        assert!(s.report(Level::Warn, "saturated"));
        assert_eq!(s.last(), Some("saturated"));
    }

    #[test]
    fn external_targets() {
        assert!(is_external("rustdds::rtps::writer"));
        assert!(is_external("ros2_client::node"));
        assert!(!is_external("plant_node::node"));
        assert!(is_external("tracing::span::active"));
    }
}
