//! Writes MCAP files as rosbag2's MCAP storage plugin does: profile `ros2`,
//! schemas `ros2msg` named `pkg/msg/Type` holding the full definition,
//! messages `cdr`, channel metadata `offered_qos_profiles` and
//! `topic_type_hash`, and a `rosbag2` metadata record; chunked (zstd by
//! default) with message indexes, chunk indexes and a summary.

use std::{
    collections::{BTreeMap, HashMap},
    fs::File,
    io::{BufWriter, Seek, Write},
    path::Path,
};

use mcap::{records::MessageHeader, Compression, WriteOptions};
use multirotor_msgs::{to_cdr_bytes, type_info, RosMessage};

use crate::{
    schema::{qos_profiles_yaml, type_hash, OfferedQos},
    BagError,
};

/// The ROS distribution written into the `rosbag2` metadata record.
pub const ROS_DISTRO: &str = "kilted";
/// rosbag2's metadata version written in `serialized_metadata`.
pub const METADATA_VERSION: u32 = 9;
/// rosbag2's default chunk size (bytes, before compression).
pub const DEFAULT_CHUNK_SIZE: u64 = 768 * 1024;

/// How to write.
#[derive(Debug, Clone)]
pub struct WriterOptions {
    /// `None` = uncompressed chunks.
    pub compression: Option<Compression>,
    /// Chunk size target (bytes, uncompressed).
    pub chunk_size: u64,
    /// zstd level (0 = library default).
    pub compression_level: u32,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: Some(Compression::Zstd),
            chunk_size: DEFAULT_CHUNK_SIZE,
            compression_level: 0,
        }
    }
}

/// One topic of a bag being written.
#[derive(Debug, Clone)]
pub struct TopicStats {
    pub name: String,
    pub type_name: String,
    pub offered_qos_profiles: String,
    pub type_hash: String,
    pub message_count: u64,
}

/// What [`BagWriter::finish`] reports.
#[derive(Debug, Clone)]
pub struct WriteSummary {
    pub message_count: u64,
    pub topics: Vec<TopicStats>,
    pub start_ns: u64,
    pub end_ns: u64,
}

/// A channel id handed out by [`BagWriter::add_topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(u16);

/// A rosbag2-compatible MCAP writer.
pub struct BagWriter<W: Write + Seek> {
    inner: mcap::Writer<W>,
    path: String,
    channels: HashMap<String, ChannelId>,
    topics: BTreeMap<u16, TopicStats>,
    sequence: HashMap<u16, u32>,
    count: u64,
    start_ns: u64,
    end_ns: u64,
    finished: bool,
}

impl BagWriter<BufWriter<File>> {
    /// Create (truncate) `path`.
    pub fn create(path: &Path, options: &WriterOptions) -> Result<Self, BagError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
        }
        let f = File::create(path).map_err(|e| BagError::io(path, e))?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Self::new(BufWriter::with_capacity(256 * 1024, f), &name, options)
    }
}

impl<W: Write + Seek> BagWriter<W> {
    /// Write to `w`; `file_name` goes into the rosbag2 metadata.
    pub fn new(w: W, file_name: &str, options: &WriterOptions) -> Result<Self, BagError> {
        let opts = WriteOptions::new()
            .profile("ros2")
            .library(format!("multirotor_bag {}", env!("CARGO_PKG_VERSION")))
            .compression(options.compression)
            .compression_level(options.compression_level)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .use_chunks(true);
        let inner = opts.create(w)?;
        Ok(BagWriter {
            inner,
            path: file_name.to_string(),
            channels: HashMap::new(),
            topics: BTreeMap::new(),
            sequence: HashMap::new(),
            count: 0,
            start_ns: u64::MAX,
            end_ns: 0,
            finished: false,
        })
    }

    /// Add a topic (absolute name, e.g. `/state`) of type `type_name`
    /// (`pkg/msg/Name`), offered with `qos`. The schema is the type's full
    /// definition; the type must be one of [`multirotor_msgs::ALL_TYPES`].
    /// Adding the same topic again returns its channel.
    pub fn add_topic(
        &mut self,
        topic: &str,
        type_name: &str,
        qos: &[OfferedQos],
    ) -> Result<ChannelId, BagError> {
        if let Some(&c) = self.channels.get(topic) {
            return Ok(c);
        }
        let info = type_info(type_name).ok_or_else(|| BagError::UnknownType(type_name.into()))?;
        let schema =
            self.inner
                .add_schema(info.type_name, "ros2msg", info.full_definition.as_bytes())?;
        let qos_yaml = qos_profiles_yaml(qos);
        let hash = type_hash(info.type_name)?;
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), qos_yaml.clone());
        meta.insert("topic_type_hash".to_string(), hash.clone());
        let id = self.inner.add_channel(schema, topic, "cdr", &meta)?;
        let c = ChannelId(id);
        self.channels.insert(topic.to_string(), c);
        self.topics.insert(
            id,
            TopicStats {
                name: topic.to_string(),
                type_name: info.type_name.to_string(),
                offered_qos_profiles: qos_yaml,
                type_hash: hash,
                message_count: 0,
            },
        );
        Ok(c)
    }

    /// [`BagWriter::add_topic`] for the type `M`.
    pub fn add_typed_topic<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: &[OfferedQos],
    ) -> Result<ChannelId, BagError> {
        self.add_topic(topic, M::TYPE_NAME, qos)
    }

    /// Write serialized bytes (encapsulation header included) with log
    /// time (receive time) and publish time in ns.
    pub fn write_raw(
        &mut self,
        channel: ChannelId,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let seq = self.sequence.entry(channel.0).or_insert(0);
        *seq = seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel.0,
            sequence: *seq,
            log_time,
            publish_time,
        };
        self.inner.write_to_known_channel(&header, data)?;
        if let Some(t) = self.topics.get_mut(&channel.0) {
            t.message_count += 1;
        }
        self.count += 1;
        self.start_ns = self.start_ns.min(log_time);
        self.end_ns = self.end_ns.max(log_time);
        Ok(())
    }

    /// Serialize `msg` to CDR and write it.
    pub fn write<M: RosMessage>(
        &mut self,
        channel: ChannelId,
        log_time: u64,
        publish_time: u64,
        msg: &M,
    ) -> Result<(), BagError> {
        let bytes = to_cdr_bytes(msg).map_err(|e| BagError::Encode(e.to_string()))?;
        self.write_raw(channel, log_time, publish_time, &bytes)
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.count
    }

    /// Finish the current chunk and flush it to the file, so that a reader
    /// gets everything written so far even if the process dies next.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.inner.flush()?;
        Ok(())
    }

    /// The rosbag2 `serialized_metadata` YAML (BagMetadata, version 9).
    fn serialized_metadata(&self) -> String {
        let (start, duration) = if self.count == 0 {
            (0, 0)
        } else {
            (self.start_ns, self.end_ns - self.start_ns)
        };
        let mut y = String::new();
        y.push_str(&format!("version: {METADATA_VERSION}\n"));
        y.push_str("storage_identifier: mcap\n");
        y.push_str(&format!("duration:\n  nanoseconds: {duration}\n"));
        y.push_str(&format!(
            "starting_time:\n  nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!("message_count: {}\n", self.count));
        if self.topics.is_empty() {
            y.push_str("topics_with_message_count: []\n");
        } else {
            y.push_str("topics_with_message_count:\n");
            for t in self.topics.values() {
                y.push_str("  - topic_metadata:\n");
                y.push_str(&format!("      name: {}\n", t.name));
                y.push_str(&format!("      type: {}\n", t.type_name));
                y.push_str("      serialization_format: cdr\n");
                if t.offered_qos_profiles == "[]" {
                    y.push_str("      offered_qos_profiles: []\n");
                } else {
                    y.push_str("      offered_qos_profiles:\n");
                    for line in t.offered_qos_profiles.lines() {
                        y.push_str(&format!("        {line}\n"));
                    }
                }
                y.push_str(&format!("      type_description_hash: {}\n", t.type_hash));
                y.push_str(&format!("    message_count: {}\n", t.message_count));
            }
        }
        y.push_str("compression_format: \"\"\n");
        y.push_str("compression_mode: \"\"\n");
        y.push_str(&format!("relative_file_paths:\n  - {}\n", self.path));
        y.push_str("files:\n");
        y.push_str(&format!("  - path: {}\n", self.path));
        y.push_str(&format!(
            "    starting_time:\n      nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!("    duration:\n      nanoseconds: {duration}\n"));
        y.push_str(&format!("    message_count: {}\n", self.count));
        y.push_str("custom_data: ~\n");
        y.push_str(&format!("ros_distro: {ROS_DISTRO}"));
        y
    }

    /// Write the `rosbag2` metadata record, the summary and the footer.
    pub fn finish(mut self) -> Result<WriteSummary, BagError> {
        self.finish_in_place()
    }

    fn finish_in_place(&mut self) -> Result<WriteSummary, BagError> {
        let mut meta = BTreeMap::new();
        meta.insert(
            "serialized_metadata".to_string(),
            self.serialized_metadata(),
        );
        meta.insert("ROS_DISTRO".to_string(), ROS_DISTRO.to_string());
        self.inner.write_metadata(&mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: meta,
        })?;
        self.inner.finish()?;
        self.finished = true;
        Ok(WriteSummary {
            message_count: self.count,
            topics: self.topics.values().cloned().collect(),
            start_ns: if self.count == 0 { 0 } else { self.start_ns },
            end_ns: self.end_ns,
        })
    }
}

impl<W: Write + Seek> Drop for BagWriter<W> {
    fn drop(&mut self) {
        if !self.finished {
            // Best effort: a writer dropped on an error path still leaves a
            // valid file. Errors here have nowhere to go.
            let _ = self.finish_in_place();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_msgs::msg::FaultSet;
    use std::io::Cursor;

    #[test]
    fn writes_a_rosbag2_mcap() {
        let mut buf = Cursor::new(Vec::new());
        {
            let mut w = BagWriter::new(&mut buf, "t.mcap", &WriterOptions::default()).unwrap();
            let c = w
                .add_typed_topic::<FaultSet>("/fault_set", &[multirotor_ros::qos::latched().into()])
                .unwrap();
            for i in 0..100u64 {
                w.write(
                    c,
                    1000 + i,
                    i,
                    &FaultSet {
                        failed_motors: vec![(i % 4) as u8 + 1],
                        ..Default::default()
                    },
                )
                .unwrap();
            }
            let s = w.finish().unwrap();
            assert_eq!(s.message_count, 100);
        }
        let bytes = buf.into_inner();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.unwrap();
        assert_eq!(stats.message_count, 100);
        assert_eq!(summary.chunk_indexes.len(), 1);
        assert_eq!(summary.chunk_indexes[0].compression, "zstd");
        let ch = summary.channels.values().next().unwrap();
        assert_eq!(ch.topic, "/fault_set");
        assert_eq!(ch.message_encoding, "cdr");
        let schema = ch.schema.as_ref().unwrap();
        assert_eq!(schema.name, "multirotor_msgs/msg/FaultSet");
        assert_eq!(schema.encoding, "ros2msg");
        assert!(ch.metadata["topic_type_hash"].starts_with("RIHS01_"));
        assert!(ch.metadata["offered_qos_profiles"].contains("transient_local"));
        let mi = &summary.metadata_indexes;
        assert_eq!(mi.len(), 1);
        let md = mcap::read::metadata(&bytes, &mi[0]).unwrap();
        assert_eq!(md.name, "rosbag2");
        assert_eq!(md.metadata["ROS_DISTRO"], "kilted");
        assert!(md.metadata["serialized_metadata"].contains("message_count: 100"));
        // header profile
        let mut profile = None;
        for r in mcap::read::LinearReader::new(&bytes).unwrap() {
            if let mcap::records::Record::Header(h) = r.unwrap() {
                profile = Some(h.profile);
            }
        }
        assert_eq!(profile.as_deref(), Some("ros2"));
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(msgs.len(), 100);
        assert_eq!(msgs[3].log_time, 1003);
        assert_eq!(msgs[3].publish_time, 3);
        let m: FaultSet = multirotor_msgs::from_cdr_bytes(&msgs[3].data).unwrap();
        assert_eq!(m.failed_motors, vec![4]);
        assert_eq!(&msgs[0].data[..4], &[0, 1, 0, 0]);
    }

    #[test]
    fn unknown_type_is_an_error() {
        let mut buf = Cursor::new(Vec::new());
        let mut w = BagWriter::new(&mut buf, "t.mcap", &WriterOptions::default()).unwrap();
        let e = w.add_topic("/x", "nope_msgs/msg/Nope", &[]).unwrap_err();
        assert!(e.to_string().contains("nope_msgs/msg/Nope"), "{e}");
    }

    #[test]
    fn flushed_chunks_survive_a_kill() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("killed.mcap");
        let mut w = BagWriter::create(&path, &WriterOptions::default()).unwrap();
        let c = w.add_typed_topic::<FaultSet>("/fault_set", &[]).unwrap();
        for i in 0..10u64 {
            w.write(c, i, i, &FaultSet::default()).unwrap();
        }
        w.flush().unwrap();
        for i in 10..20u64 {
            w.write(c, i, i, &FaultSet::default()).unwrap();
        }
        std::mem::forget(w); // as if killed: the open chunk, summary and footer never written
        let bytes = std::fs::read(&path).unwrap();
        let r = crate::reader::read_lenient(&bytes).unwrap();
        assert_eq!(r.messages.len(), 10);
        assert!(r.error.is_some());
    }
}
