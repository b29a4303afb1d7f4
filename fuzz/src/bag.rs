//! Target `bag`: the bag tools' reading of MCAP files.
//!
//! Seeds are small bags written with the project's own writer
//! ([`multirotor_bag::BagWriter`]: zstd and uncompressed chunks, every
//! system topic, rosbag2 metadata), then mutated: bit flips, truncation (a
//! recorder killed mid-chunk), junk, record lengths and counts set to
//! 0xFFFFFFFF and other corner cases. Each input goes through
//! [`multirotor_bag::read_lenient`] (what `bag info`, `recover`, `play`
//! and `plot` read with), `info_text`, the typed decode the plotter does
//! (`state`, `allocation`, `fault_set`), the recorder's stamp reader, and
//! the QoS YAML that `bag play` parses from every channel.
//!
//! Not in `--target all` yet: the `mcap` crate (0.24) trusts the lengths
//! in a file. [`multirotor_bag::read_lenient`] now checks records and chunks
//! before handing them over, which removed what this target found first (a
//! subtraction overflow panic in its chunk reader, multi-gigabyte reads of
//! record lengths, and an endless loop on a zstd chunk whose compressed size
//! is damaged); what remains are string and map lengths inside a record
//! (binrw's `count_with` reserves the announced length, up to 4 GiB, before
//! reading), reported as allocation failures:
//! `fuzz --target bag --seed 1 --index 27` (`FUZZ_ALLOC_BACKTRACE=1` shows
//! where).

use std::path::Path;

use multirotor_bag::{
    dds::stamp_ns, read_lenient, reader::info_text, schema::parse_qos_profiles, BagWriter,
    WriterOptions,
};
use multirotor_model::{FaultSet, FrameKind, State};
use multirotor_msgs::msg;
use multirotor_ros::{convert, topics};

use crate::{
    mutate::{hex, mutate_cdr},
    rng::Rng,
    Target,
};

/// One `bag` input: the bytes of a file.
pub struct BagInput {
    bytes: Vec<u8>,
}

/// The `bag` target.
pub struct BagTarget {
    seeds: Vec<Vec<u8>>,
}

/// A small bag of the closed loop's topics, written to `path`.
fn write_seed(path: &Path, compressed: bool) -> Result<Vec<u8>, String> {
    let options = WriterOptions {
        compression: compressed.then_some(mcap::Compression::Zstd),
        chunk_size: 2048,
        ..WriterOptions::default()
    };
    let e = |e: multirotor_bag::BagError| e.to_string();
    let mut w = BagWriter::create(path, &options).map_err(e)?;
    let qos = |spec_qos| vec![multirotor_bag::schema::OfferedQos::from(spec_qos)];
    let state = w
        .add_typed_topic::<msg::MultirotorState>("/state", &qos(topics::STATE.publisher_qos()))
        .map_err(e)?;
    let faults = w
        .add_typed_topic::<msg::FaultSet>("/fault_set", &qos(topics::FAULT_SET.publisher_qos()))
        .map_err(e)?;
    let alloc = w
        .add_typed_topic::<msg::Allocation>("/allocation", &qos(topics::ALLOCATION.publisher_qos()))
        .map_err(e)?;
    let clock = w
        .add_typed_topic::<multirotor_msgs::rosgraph_msgs::Clock>(
            "/clock",
            &qos(topics::CLOCK.publisher_qos()),
        )
        .map_err(e)?;
    let a = multirotor_model::Allocator::new(
        multirotor_model::Frame::thesis(FrameKind::Hexa),
        FaultSet::none(FrameKind::Hexa),
    )
    .and_then(|a| a.solve(&multirotor_model::FlightState::hover()))
    .map_err(|e| e.to_string())?;
    w.write(alloc, 1, 1, &convert::allocation_msg(0.0, &a))
        .map_err(e)?;
    w.write(
        faults,
        2,
        2,
        &convert::fault_set_msg(&FaultSet::none(FrameKind::Hexa)),
    )
    .map_err(e)?;
    for k in 0..20u64 {
        let t = k as f64 * 1e-3;
        let s = State::default();
        w.write(
            state,
            10 + k,
            10 + k,
            &convert::state_msg(t, &s, &[4000.0; 6]),
        )
        .map_err(e)?;
        w.write(clock, 10 + k, 10 + k, &convert::clock_msg(t))
            .map_err(e)?;
    }
    w.finish().map_err(e)?;
    std::fs::read(path).map_err(|e| e.to_string())
}

impl BagTarget {
    /// Seeds with uncompressed and with zstd chunks.
    pub fn new() -> BagTarget {
        let dir = std::env::temp_dir();
        let mut seeds = Vec::new();
        for compressed in [false, true] {
            let path = dir.join(format!(
                "multirotor_fuzz_seed_{}_{compressed}.mcap",
                std::process::id()
            ));
            match write_seed(&path, compressed) {
                Ok(b) => seeds.push(b),
                Err(e) => eprintln!("fuzz bag: cannot write a seed bag: {e}"),
            }
            let _ = std::fs::remove_file(&path);
        }
        if seeds.is_empty() {
            seeds.push(mcap::MAGIC.to_vec());
        }
        BagTarget { seeds }
    }
}

impl Default for BagTarget {
    fn default() -> Self {
        Self::new()
    }
}

impl Target for BagTarget {
    type Input = BagInput;

    fn name(&self) -> &'static str {
        "bag"
    }

    fn generate(&mut self, rng: &mut Rng) -> BagInput {
        let mut bytes = rng.pick(&self.seeds).clone();
        if rng.chance(0.02) {
            let n = rng.below(256);
            bytes = mcap::MAGIC.to_vec();
            bytes.extend(rng.bytes(n));
        } else {
            let other = rng.pick(&self.seeds).clone();
            // keep the magic more often than not, so records get parsed
            let keep = rng.chance(0.8);
            for _ in 0..rng.range(1, 3) {
                mutate_cdr(rng, &mut bytes, &other);
            }
            if keep && bytes.len() >= 8 {
                bytes[..8].copy_from_slice(mcap::MAGIC);
            }
        }
        BagInput { bytes }
    }

    fn execute(&mut self, input: &BagInput) -> Result<(), String> {
        let c = read_lenient(&input.bytes).map_err(|e| e.to_string())?;
        let _ = info_text(Path::new("fuzz.mcap"), &c);
        for t in c.topics.values() {
            if let Some(y) = t.metadata.get("offered_qos_profiles") {
                let _ = parse_qos_profiles(y);
            }
        }
        for m in &c.messages {
            if let Some(t) = c.topics.get(&m.channel) {
                let _ = stamp_ns(&t.type_name, &m.data);
            }
        }
        let states = c.decode::<msg::MultirotorState>("state");
        let _ = c.decode::<msg::Allocation>("allocation");
        let _ = c.decode::<msg::FaultSet>("fault_set");
        if let Some(e) = &c.error {
            return Err(format!("read stopped: {e}"));
        }
        states.map(|_| ()).map_err(|e| e.to_string())
    }

    fn describe(&self, input: &BagInput) -> String {
        format!("{} bytes {}", input.bytes.len(), hex(&input.bytes))
    }
}
