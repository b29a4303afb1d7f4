//! `bag recover`: rewrite the readable part of a damaged or incomplete bag
//! (e.g. a recorder killed with SIGKILL) into a valid, indexed file.

use std::{
    collections::{BTreeMap, HashMap},
    fs::File,
    io::BufWriter,
    path::Path,
};

use crate::{read_lenient, BagError};

/// What was recovered.
#[derive(Debug, Clone)]
pub struct Recovered {
    pub messages: usize,
    pub topics: usize,
    /// Why reading the input stopped, if it was damaged.
    pub stopped: Option<String>,
    pub input_complete: bool,
}

/// Copy every readable schema, channel, message and metadata record of
/// `input` into a new file `output` (same ids, profile and compression
/// zstd), with summary and indexes.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, BagError> {
    if input == output {
        return Err(BagError::Usage(
            "recover needs a different output file".into(),
        ));
    }
    let bytes = std::fs::read(input).map_err(|e| BagError::io(input, e))?;
    let c = read_lenient(&bytes)?;
    let f = File::create(output).map_err(|e| BagError::io(output, e))?;
    let profile = if c.profile.is_empty() {
        "ros2".to_string()
    } else {
        c.profile.clone()
    };
    let mut w = mcap::WriteOptions::new()
        .profile(profile)
        .library(format!(
            "multirotor_bag {} (recovered)",
            env!("CARGO_PKG_VERSION")
        ))
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .chunk_size(Some(crate::writer::DEFAULT_CHUNK_SIZE))
        .create(BufWriter::new(f))?;
    let mut ids: HashMap<u16, u16> = HashMap::new();
    for t in c.topics.values() {
        let schema = if t.schema_encoding.is_empty() && t.type_name.is_empty() {
            0
        } else {
            w.add_schema(&t.type_name, &t.schema_encoding, &t.schema_data)?
        };
        let id = w.add_channel(schema, &t.topic, &t.message_encoding, &t.metadata)?;
        ids.insert(t.id, id);
    }
    let mut n = 0;
    for m in &c.messages {
        let Some(&id) = ids.get(&m.channel) else {
            continue;
        };
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
            },
            &m.data,
        )?;
        n += 1;
    }
    for (name, meta) in &c.metadata {
        w.write_metadata(&mcap::records::Metadata {
            name: name.clone(),
            metadata: meta.clone(),
        })?;
    }
    if !c.metadata.iter().any(|(n, _)| n == "rosbag2") {
        let mut meta = BTreeMap::new();
        meta.insert(
            "ROS_DISTRO".to_string(),
            crate::writer::ROS_DISTRO.to_string(),
        );
        w.write_metadata(&mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: meta,
        })?;
    }
    w.finish()?;
    Ok(Recovered {
        messages: n,
        topics: ids.len(),
        stopped: c.error.clone(),
        input_complete: c.complete,
    })
}
