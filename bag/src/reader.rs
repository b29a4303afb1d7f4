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
    // The mcap crate trusts the lengths in the file: hand it only the part
    // whose records are sound (see `sound_prefix`).
    let (sound, damage) = sound_prefix(bytes);
    let reader = mcap::read::ChunkFlattener::new_with_options(
        &bytes[..sound],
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
    if let Some(reason) = damage {
        out.complete = false;
        out.error.get_or_insert(reason);
    }
    Ok(out)
}

/// Largest uncompressed chunk accepted (the writer's chunks are far smaller).
const MAX_CHUNK: u64 = 1 << 30;

fn le_u64(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(
        b.get(at..at.checked_add(8)?)?.try_into().ok()?,
    ))
}

fn le_u32(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(
        b.get(at..at.checked_add(4)?)?.try_into().ok()?,
    ))
}

/// Whether `records` is a whole number of records (opcode, u64 length,
/// body), each within it.
fn records_fit(records: &[u8]) -> bool {
    let mut pos = 0usize;
    while pos < records.len() {
        let Some(len) = le_u64(records, pos + 1) else {
            return false;
        };
        match usize::try_from(len)
            .ok()
            .and_then(|l| (pos + 9).checked_add(l))
        {
            Some(end) if end <= records.len() => pos = end,
            _ => return false,
        }
    }
    true
}

/// Why the chunk record body `body` cannot be read safely, if it cannot:
/// header fields out of bounds, records that overrun the chunk, a zstd
/// stream that does not decompress to the size the header announces.
fn chunk_problem(body: &[u8]) -> Option<String> {
    let cut = || "its header is cut off".to_string();
    let check = || -> Result<(), String> {
        let uncompressed_size = le_u64(body, 16).ok_or_else(cut)?;
        let compression_len = le_u32(body, 28).ok_or_else(cut)? as usize;
        let records_at = 32usize.checked_add(compression_len).ok_or_else(cut)?;
        let compression = body.get(32..records_at).ok_or_else(cut)?;
        let compressed_size = le_u64(body, records_at).ok_or_else(cut)?;
        let data = usize::try_from(compressed_size)
            .ok()
            .and_then(|n| body.get(records_at + 8..(records_at + 8).checked_add(n)?))
            .ok_or("its records overrun it")?;
        if uncompressed_size > MAX_CHUNK {
            return Err(format!("it claims {uncompressed_size} uncompressed bytes"));
        }
        match compression {
            b"" if compressed_size != uncompressed_size || !records_fit(data) => {
                return Err("its records do not fit it".into());
            }
            b"zstd" => {
                use std::io::Read;
                let mut out = Vec::new();
                let decoded = zstd::stream::read::Decoder::new(data)
                    .and_then(|d| d.take(uncompressed_size + 1).read_to_end(&mut out));
                match decoded {
                    Ok(n) if n as u64 == uncompressed_size && records_fit(&out) => {}
                    _ => return Err("it does not decompress to its records".into()),
                }
            }
            // lz4 and others are left to the mcap crate
            _ => {}
        }
        Ok(())
    };
    check().err()
}

/// The length of the prefix of `bytes` whose records are sound, and why the
/// rest is not. The `mcap` crate (0.24) trusts every length it reads: a
/// damaged length makes it allocate gigabytes, panic (an overflow in its
/// chunk reader) or, with zstd, loop forever; so records are checked here
/// first — each record within the file, each chunk's header and records
/// within the chunk, a zstd chunk decompressing to the size it announces —
/// and reading stops before the first damaged one.
fn sound_prefix(bytes: &[u8]) -> (usize, Option<String>) {
    if bytes.len() < 8 || &bytes[..8] != mcap::MAGIC {
        // the mcap crate reports the missing magic itself
        return (bytes.len(), None);
    }
    let mut pos = 8usize;
    while pos < bytes.len() {
        if bytes[pos..] == *mcap::MAGIC {
            return (bytes.len(), None);
        }
        let op = bytes[pos];
        let end = le_u64(bytes, pos + 1)
            .and_then(|l| usize::try_from(l).ok())
            .and_then(|l| (pos + 9).checked_add(l))
            .filter(|&end| end <= bytes.len());
        let Some(end) = end else {
            return (
                pos,
                Some(format!(
                    "the record at byte {pos} is cut off or its length is damaged"
                )),
            );
        };
        if op == 0x06 {
            if let Some(why) = chunk_problem(&bytes[pos + 9..end]) {
                return (pos, Some(format!("damaged chunk at byte {pos}: {why}")));
            }
        }
        pos = end;
    }
    (bytes.len(), None)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BagWriter, WriterOptions};
    use multirotor_msgs::msg::FaultSet;
    use std::io::Cursor;

    /// A bag of `n` fault sets in small chunks, zstd or not.
    fn bag(zstd: bool, n: u32) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        {
            let options = WriterOptions {
                compression: zstd.then_some(mcap::Compression::Zstd),
                chunk_size: 64,
                ..WriterOptions::default()
            };
            let mut w = BagWriter::new(&mut buf, "t.mcap", &options).unwrap();
            let c = w
                .add_typed_topic::<FaultSet>("/fault_set", &[multirotor_ros::qos::latched().into()])
                .unwrap();
            for i in 0..n {
                let m = FaultSet {
                    failed_motors: vec![(i % 6 + 1) as u8],
                    ..Default::default()
                };
                w.write(c, 1000 + u64::from(i), 0, &m).unwrap();
            }
            w.finish().unwrap();
        }
        buf.into_inner()
    }

    /// Offsets of the chunk records (opcode 6), walking the top level.
    fn chunks(b: &[u8]) -> Vec<usize> {
        let mut out = Vec::new();
        let mut pos = 8;
        while pos + 9 <= b.len() && b[pos..] != *mcap::MAGIC {
            if b[pos] == 0x06 {
                out.push(pos);
            }
            pos += 9 + le_u64(b, pos + 1).unwrap() as usize;
        }
        out
    }

    #[test]
    fn a_sound_bag_is_read_whole() {
        for zstd in [false, true] {
            let b = bag(zstd, 40);
            assert_eq!(sound_prefix(&b), (b.len(), None));
            let c = read_lenient(&b).unwrap();
            assert!(c.complete && c.error.is_none());
            assert_eq!(c.messages.len(), 40);
        }
    }

    #[test]
    fn damaged_lengths_stop_reading_before_the_damage() {
        for zstd in [false, true] {
            let b = bag(zstd, 40);
            let ch = chunks(&b);
            assert!(ch.len() >= 3, "{} chunks", ch.len());
            let third = ch[2];
            // the compressed size of the third chunk (after its compression string)
            let clen = le_u32(&b, third + 9 + 28).unwrap() as usize;
            let at = third + 9 + 32 + clen;
            for bad in [0u64, 1, 0xFFFF_FFFF, u64::MAX] {
                let mut d = b.clone();
                d[at..at + 8].copy_from_slice(&bad.to_le_bytes());
                let (n, why) = sound_prefix(&d);
                assert_eq!(n, third, "zstd {zstd}, size {bad}");
                assert!(why.is_some());
                let c = read_lenient(&d).unwrap();
                assert!(!c.complete);
                assert!(c.error.is_some());
                // the first two chunks are read
                assert!(!c.messages.is_empty() && c.messages.len() < 40);
            }
            // a record length beyond the file
            let mut d = b.clone();
            d[third + 1..third + 9].copy_from_slice(&u64::MAX.to_le_bytes());
            assert_eq!(sound_prefix(&d).0, third);
            assert!(read_lenient(&d).unwrap().error.is_some());
        }
    }
}
