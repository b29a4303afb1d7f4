//! rosbag2-compatible MCAP bags of the multirotor: the writer
//! ([`writer::BagWriter`]), a lenient reader ([`reader`]), recording from and
//! playing onto DDS ([`record`], [`play`]), recovery of killed recordings
//! ([`recover`]), PNG plots ([`plot`]) and the example bags written offline
//! from the closed-loop model ([`examples`]).
//!
//! The binary `bag` wraps them: `bag record | play | info | recover | plot |
//! make-examples`.

pub mod dds;
pub mod examples;
pub mod play;
pub mod plot;
pub mod reader;
pub mod record;
pub mod recover;
pub mod schema;
pub mod writer;

use std::path::Path;

pub use reader::{read_bag, read_lenient, BagContents, BagMessage, TopicInfo};
pub use writer::{BagWriter, ChannelId, WriterOptions};

/// What can go wrong with a bag.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("unknown message type `{0}` (the bag tools know the types of multirotor_msgs and the standard ones it uses)")]
    UnknownType(String),
    #[error("schema: {0}")]
    Schema(String),
    #[error("cannot serialize a message: {0}")]
    Encode(String),
    #[error("cannot decode a message on {topic}: {reason}")]
    Decode { topic: String, reason: String },
    #[error("{path} is damaged or incomplete ({reason}); `bag recover {path} OUT.mcap` rewrites its readable part")]
    Damaged { path: String, reason: String },
    #[error("model: {0}")]
    Model(#[from] multirotor_model::ModelError),
    #[error("ROS: {0}")]
    Ros(#[from] multirotor_ros::RosError),
    #[error("DDS: {0}")]
    Dds(String),
    #[error("plot: {0}")]
    Plot(String),
    #[error("{0}")]
    Usage(String),
}

impl BagError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> BagError {
        BagError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// Nanoseconds of simulated time `t` (s); negative or non-finite → 0.
pub fn sim_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}
