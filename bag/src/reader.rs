//! Reading bags: every record from start to end, leniently (a file cut off
//! by a kill yields its completed chunks), and a summary for `bag info`.

use std::{collections::BTreeMap, path::Path};

use mcap::records::Record;
use multirotor_msgs::{from_cdr_bytes, RosMessage};

use crate::BagError;

/// A channel (topic) of a bag.
#[derive(Debug, Clone)]
pub struct TopicInfo {
    pub id: u16,
    pub topic: String,
    /// The schema name, `pkg/msg/Type` in rosbag2 bags.
    pub type_name: String,
    pub schema_encoding: String,
    pub schema_data: Vec<u8>,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// One message.
#[derive(Debug, Clone)]
pub struct BagMessage {
    pub channel: u16,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// Everything readable in a file.
#[derive(Debug, Clone, Default)]
pub struct BagContents {
    pub profile: String,
    pub library: String,
    pub topics: BTreeMap<u16, TopicInfo>,
    pub messages: Vec<BagMessage>,
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Whether the file ended with a footer and its magic (a complete file).
    pub complete: bool,
    /// Why reading stopped early, if it did.
    pub error: Option<String>,
}

impl BagContents {
    /// The channel of `topic` (absolute or relative name).
    pub fn topic(&self, topic: &str) -> Option<&TopicInfo> {
        let abs = absolute(topic);
        self.topics.values().find(|t| t.topic == abs)
    }

    /// The messages of `topic` decoded as `M`, with their log times.
    pub fn decode<M: RosMessage>(&self, topic: &str) -> Result<Vec<(u64, M)>, BagError> {
        let Some(info) = self.topic(topic) else {
            return Ok(Vec::new());
        };
        if info.type_name != M::TYPE_NAME {
            return Err(BagError::Schema(format!(
                "{} holds {}, not {}",
                info.topic,
                info.type_name,
                M::TYPE_NAME
            )));
        }
        self.messages
            .iter()
            .filter(|m| m.channel == info.id)
            .map(|m| {
                from_cdr_bytes::<M>(&m.data)
                    .map(|v| (m.log_time, v))
                    .map_err(|e| BagError::Decode {
                        topic: info.topic.clone(),
                        reason: e.to_string(),
                    })
            })
            .collect()
    }
}

/// `/name` for `name`.
pub fn absolute(topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("/{topic}")
    }
}

/// Read every record that can be read, stopping at the first damaged or
/// missing one (a chunk cut off by a kill), and say why in `error`.
pub fn read_lenient(bytes: &[u8]) -> Result<BagContents, BagError> {
    let mut out = BagContents::default();
    let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
    let reader = mcap::read::ChunkFlattener::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )?;
    for record in reader {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                out.error = Some(e.to_string());
                break;
            }
        };
        match record {
            Record::Header(h) => {
                out.profile = h.profile;
                out.library = h.library;
            }
            Record::Schema { header, data } => {
                schemas.insert(header.id, (header.name, header.encoding, data.into_owned()));
            }
            Record::Channel(c) => {
                let (type_name, enc, data) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                out.topics.entry(c.id).or_insert(TopicInfo {
                    id: c.id,
                    topic: c.topic,
                    type_name,
                    schema_encoding: enc,
                    schema_data: data,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                });
            }
            Record::Message { header, data } => out.messages.push(BagMessage {
                channel: header.channel_id,
                sequence: header.sequence,
                log_time: header.log_time,
                publish_time: header.publish_time,
                data: data.into_owned(),
            }),
            Record::Metadata(m) => out.metadata.push((m.name, m.metadata)),
            Record::Footer(_) => out.complete = true,
            _ => {}
        }
    }
    // A footer without the closing magic is not complete.
    if out.complete && !bytes.ends_with(mcap::MAGIC) {
        out.complete = false;
    }
    Ok(out)
}

/// Read a whole bag file; an incomplete or damaged file is an error that
/// points to `bag recover`.
pub fn read_bag(path: &Path) -> Result<BagContents, BagError> {
    let bytes = std::fs::read(path).map_err(|e| BagError::io(path, e))?;
    let c = read_lenient(&bytes).map_err(|e| BagError::Damaged {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    if let Some(reason) = &c.error {
        return Err(BagError::Damaged {
            path: path.display().to_string(),
            reason: reason.clone(),
        });
    }
    if !c.complete {
        return Err(BagError::Damaged {
            path: path.display().to_string(),
            reason: "no footer (the recorder was killed?)".into(),
        });
    }
    Ok(c)
}

/// `bag info`: topics, types, counts, duration.
pub fn info_text(path: &Path, c: &BagContents) -> String {
    let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
    let (mut start, mut end) = (u64::MAX, 0u64);
    for m in &c.messages {
        *counts.entry(m.channel).or_default() += 1;
        start = start.min(m.log_time);
        end = end.max(m.log_time);
    }
    let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let duration = if c.messages.is_empty() {
        0.0
    } else {
        (end - start) as f64 * 1e-9
    };
    let mut s = String::new();
    s.push_str(&format!("Files:             {}\n", path.display()));
    s.push_str(&format!(
        "Bag size:          {:.1} KiB\n",
        size as f64 / 1024.0
    ));
    s.push_str("Storage id:        mcap\n");
    s.push_str(&format!("Profile:           {}\n", c.profile));
    if let Some((_, m)) = c.metadata.iter().find(|(n, _)| n == "rosbag2") {
        if let Some(d) = m.get("ROS_DISTRO") {
            s.push_str(&format!("ROS distro:        {d}\n"));
        }
    }
    s.push_str(&format!("Duration:          {duration:.3}s\n"));
    if !c.messages.is_empty() {
        s.push_str(&format!(
            "Start:             {:.3} s\nEnd:               {:.3} s\n",
            start as f64 * 1e-9,
            end as f64 * 1e-9
        ));
    }
    s.push_str(&format!("Messages:          {}\n", c.messages.len()));
    let mut first = true;
    for t in c.topics.values() {
        let label = if first {
            "Topic information: "
        } else {
            "                   "
        };
        first = false;
        s.push_str(&format!(
            "{label}Topic: {} | Type: {} | Count: {} | Serialization Format: {}\n",
            t.topic,
            t.type_name,
            counts.get(&t.id).copied().unwrap_or(0),
            t.message_encoding
        ));
    }
    if !c.complete {
        s.push_str("Incomplete file: no summary/footer; `bag recover` rewrites it\n");
    }
    s
}
