//! The crate's error type.

use std::time::Duration;

use crate::{args::ArgsError, env::EnvError, params::ParamError, security::SecurityError};

/// Anything that can go wrong setting up or running a node.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// A bad ROS environment variable.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A bad ROS command-line argument.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// A bad parameter value.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// `ROS_SECURITY_STRATEGY=Enforce` and no usable enclave (or a bad
    /// enclave name).
    #[error("refusing to start unsecured: {0}")]
    Security(#[from] SecurityError),
    /// RustDDS could not create the DomainParticipant.
    #[error("cannot open DDS domain {domain}: {reason}")]
    Participant {
        /// The ROS_DOMAIN_ID in use.
        domain: u16,
        /// What RustDDS said.
        reason: String,
    },
    /// ros2-client could not create the node.
    #[error("cannot create node `{name}`: {reason}")]
    Node {
        /// The fully qualified node name.
        name: String,
        /// What went wrong.
        reason: String,
    },
    /// A topic name that ROS does not accept.
    #[error("bad topic name `{name}`: {reason}")]
    TopicName {
        /// The name as given.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Creating a publisher or subscription failed.
    #[error("cannot create {what} on `{topic}`: {reason}")]
    Create {
        /// "publisher" or "subscription".
        what: &'static str,
        /// The resolved topic name.
        topic: String,
        /// What DDS said.
        reason: String,
    },
    /// Writing a message failed.
    #[error("cannot publish on `{topic}`: {reason}")]
    Publish {
        /// The resolved topic name.
        topic: String,
        /// What DDS said.
        reason: String,
    },
    /// A wait did not finish in time.
    #[error("timed out after {:.1} s waiting for {what}", waited.as_secs_f64())]
    Timeout {
        /// What was waited for.
        what: String,
        /// How long.
        waited: Duration,
    },
    /// Setting a parameter was refused.
    #[error("cannot set parameter `{name}`: {reason}")]
    SetParameter {
        /// The parameter.
        name: String,
        /// Why.
        reason: String,
    },
    /// The signal handlers could not be installed.
    #[error("cannot install the SIGINT/SIGTERM handler: {0}")]
    Signal(#[source] std::io::Error),
}

/// Any error, for the body of a node or tool (`?` on every error type).
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// Result with [`RosError`].
pub type Result<T, E = RosError> = std::result::Result<T, E>;
