//! `bag record`: subscribe over DDS and write a bag, like
//! `ros2 bag record -s mcap`.
//!
//! Every topic gets a reliable reader with a deep history (so a 1 kHz
//! stream is not thinned out while the writer compresses); latched project
//! topics get a second, transient-local reader so that the last message sent
//! before we joined is recorded too (duplicates are dropped by writer and
//! sequence number). Receiving and writing run on different threads: the
//! DDS tasks never wait for the disk. The writer finishes a chunk at least
//! every `--flush-interval`, so a recorder killed with SIGKILL leaves a file
//! whose completed chunks stay readable (`bag recover` makes it whole).
//!
//! Times ([`TimeBase`]): by default, as `ros2 bag record`, the wall clock:
//! log time = receive time, publish time = the writer's DDS source
//! timestamp. With `--use-sim-time` (as `ros2 bag record --use-sim-time`),
//! simulated time read from `/clock`: log time = publish time = the header
//! stamp when it is simulated time, else the simulated clock when the message
//! is taken, so a bag of a simulated run has one time base (bags/README.md).

use std::{
    collections::{HashMap, HashSet},
    io::IsTerminal,
    path::PathBuf,
    sync::{
        atomic::{AtomicU64, Ordering},
        mpsc, Arc,
    },
    task::Poll,
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use futures::StreamExt;
use multirotor_msgs::RosMessage;
use multirotor_ros::{qos, sched::CpuPriority, topics, QosProfile, RosEnv, Shutdown, TopicSpec};
use ros2_client::qos::History;

use crate::{
    dds::{self, RawReader},
    reader::absolute,
    schema::OfferedQos,
    writer::WriterOptions,
    BagError, BagWriter,
};

/// `bag record` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct RecordArgs {
    /// Output file (default bags/rosbag2_<time>.mcap).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Topics to record (default: every topic of the multirotor system).
    #[arg(long, num_args = 1.., conflicts_with = "all")]
    pub topics: Vec<String>,
    /// Record every topic discovered whose type is known.
    #[arg(short, long)]
    pub all: bool,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Finish a chunk at least this often (s), bounding what a SIGKILL loses.
    #[arg(long, default_value_t = 1.0)]
    pub flush_interval: f64,
    /// Uncompressed chunks instead of zstd.
    #[arg(long)]
    pub no_compression: bool,
    /// Reader history depth per topic.
    #[arg(long, default_value_t = 1000)]
    pub depth: usize,
    /// At the end, write the counts (received, written, sequence gaps =
    /// lost, duplicates, sent before we matched; in total and per topic) to
    /// this JSON file.
    #[arg(long, value_name = "FILE")]
    pub stats: Option<PathBuf>,
    /// CPU priority of the recorder's DDS threads (its participant's event
    /// loop and the tasks that take the messages): `background` (default,
    /// SCHED_IDLE: a node thread woken for the same message never waits for
    /// the recorder; it records in the time the loop leaves idle), `low`
    /// (nice 19) or `normal`. On a machine kept busy by other work a
    /// background recorder falls behind: it reports what it lost (`--stats`,
    /// sequence gaps), and once it is far enough behind the nodes' reliable
    /// writers wait for it; record with `normal` there (multirotor_ros::sched).
    #[arg(long, default_value_t = CpuPriority::Background)]
    pub cpu_priority: CpuPriority,
    /// CPU priority of the writer thread (compression, disk): `background`
    /// (default: compressing a chunk never keeps a node thread waiting; it
    /// queues in memory meanwhile), `low` or `normal`.
    #[arg(long, default_value_t = CpuPriority::Background)]
    pub writer_priority: CpuPriority,
    /// How often (ms) the recorder's DDS thread takes what has arrived
    /// (default 1): datagrams wait in the socket buffers meanwhile instead of
    /// waking the thread one by one, and the nodes' threads, which pay for
    /// each wake-up they cause, go faster (docs/transport.md, section 5). 0:
    /// woken for every datagram.
    #[arg(long, default_value_t = 1.0, value_name = "MS")]
    pub poll_interval: f64,
    /// Log and publish times in simulated time, read from `/clock` (as
    /// `ros2 bag record --use-sim-time`): for runs whose nodes stamp with
    /// simulated time, which the plant does in both modes. `/clock` is read
    /// even when it is not among the recorded topics. Without it: the wall
    /// clock (receive time, the DDS source timestamp).
    #[arg(long)]
    pub use_sim_time: bool,
}

/// How far (ns) a header stamp may be ahead of the simulated clock and still
/// be taken for simulated time: `/clock` comes every `clock_period` (10 ms)
/// of simulated time, the plant's `state` every control period (1 ms), and
/// the recorder takes each topic's messages in batches, so the stamps of the
/// simulation's own messages run ahead of the last `/clock` it has taken; a
/// wall-clock stamp in a simulated run is decades ahead. Stamps behind the
/// clock are simulated time whatever their distance (a topic whose batches
/// the recorder takes late, a message republished with its stamp).
pub const MAX_STAMP_LEAD_NS: u64 = 1_000_000_000;

/// The recorder's clock: what log and publish time a message gets.
#[derive(Debug)]
pub enum TimeBase {
    /// Log time = receive time; publish time = the DDS source timestamp
    /// (else the receive time).
    Wall,
    /// Simulated time. The clock: the latest `/clock` (0 before the first),
    /// carried on between two by the header stamps ahead of it (by at most
    /// [`MAX_STAMP_LEAD_NS`]). A message whose header stamp is simulated
    /// time (not more than [`MAX_STAMP_LEAD_NS`] ahead of the clock) is
    /// logged and published at that stamp, so header, publish and log time
    /// agree (`ros2 bag record --use-sim-time` logs the last `/clock` it
    /// has taken instead, a clock period or more earlier); any other message
    /// (no header, or a wall-clock stamp) at the clock when it is taken.
    Sim(AtomicU64),
}

impl TimeBase {
    pub fn new(use_sim_time: bool) -> TimeBase {
        if use_sim_time {
            TimeBase::Sim(AtomicU64::new(0))
        } else {
            TimeBase::Wall
        }
    }

    /// (log time, publish time) of a message taken now: `stamp` is its
    /// header stamp ([`dds::stamp_ns`]), `is_clock` whether it is a `/clock`
    /// message (whose stamp is the clock), `source` its DDS source
    /// timestamp (ns).
    pub fn times(&self, is_clock: bool, stamp: Option<u64>, source: Option<u64>) -> (u64, u64) {
        match self {
            TimeBase::Wall => {
                let now = now_ns();
                (now, source.unwrap_or(now))
            }
            TimeBase::Sim(clock) => {
                if let (true, Some(s)) = (is_clock, stamp) {
                    // /clock is the simulated time, also when it goes back
                    clock.store(s, Ordering::Relaxed);
                    return (s, s);
                }
                let now = clock.load(Ordering::Relaxed);
                match stamp {
                    Some(s) if s <= now.saturating_add(MAX_STAMP_LEAD_NS) => {
                        if s > now {
                            clock.fetch_max(s, Ordering::Relaxed);
                        }
                        (s, s)
                    }
                    _ => (now, now),
                }
            }
        }
    }
}

/// Nanoseconds since the epoch of a DDS timestamp (None when invalid).
fn timestamp_ns(t: rustdds::Timestamp) -> Option<u64> {
    if t == rustdds::Timestamp::INVALID {
        return None;
    }
    let ticks = t.to_ticks();
    let (sec, frac) = (ticks >> 32, ticks & 0xFFFF_FFFF);
    Some(sec * 1_000_000_000 + ((frac * 1_000_000_000) >> 32))
}

/// A topic of the live system: name, type and what its publishers offer.
#[derive(Debug, Clone)]
pub struct KnownTopic {
    pub name: String,
    pub type_name: &'static str,
    pub latched: bool,
    pub offered: QosProfile,
}

fn known<M: RosMessage>(spec: TopicSpec<M>) -> KnownTopic {
    KnownTopic {
        name: absolute(spec.name),
        type_name: M::TYPE_NAME,
        latched: spec.latched,
        offered: spec.publisher_qos(),
    }
}

/// Every topic of the multirotor system (docs/interfaces.md).
pub fn system_topics() -> Vec<KnownTopic> {
    vec![
        known(topics::STATE),
        known(topics::ALLOCATION),
        known(topics::MOTOR_COMMAND),
        known(topics::FAULT_SET),
        known(topics::FLIGHT_STATE),
        known(topics::STABILIZER_STATUS),
        known(topics::CLOCK),
        known(topics::TF),
        known(topics::POSE),
        known(topics::MARKERS),
        known(topics::DISTURBANCE),
        known(topics::TF_STATIC),
        known(topics::ROBOT_DESCRIPTION),
        known(topics::WIND),
    ]
}

enum Event {
    Topic {
        index: usize,
        name: String,
        type_name: String,
        offered: Vec<OfferedQos>,
    },
    /// Messages of one topic, in the order received.
    Messages(Vec<Message>),
    Stop,
}

struct Message {
    index: usize,
    log_time: u64,
    publish_time: u64,
    bytes: Vec<u8>,
}

/// After taking what a topic's readers hold, its task waits this long before
/// looking again: a busy topic (state, motor_command at several kHz in
/// lockstep) wakes the task and the writer thread about once per pause for a
/// batch of messages, instead of once per message. The readers keep up to
/// `--depth` messages meanwhile (1000 by default, 0.2 s of a 5 kHz topic).
const BATCH_PAUSE: Duration = Duration::from_millis(2);
/// Most messages handed to the writer thread at once.
const MAX_BATCH: usize = 256;

#[derive(Default)]
struct Counters {
    received: AtomicU64,
    duplicates: AtomicU64,
    lost: AtomicU64,
    before_match: AtomicU64,
    written: AtomicU64,
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

fn reader_qos(latched: bool, depth: usize) -> QosProfile {
    let base = if latched {
        qos::latched()
    } else {
        qos::default()
    };
    base.history(History::KeepLast { depth })
}

/// Per-topic dedup and loss detection over its readers.
#[derive(Default)]
struct SeqTrack {
    last: HashMap<rustdds::GUID, i64>,
    /// The channel was announced to the writer.
    announced: bool,
}

/// One subscribed topic.
struct TopicState {
    index: usize,
    name: String,
    type_name: String,
    /// Offered when no publisher is discovered (the system's own QoS).
    fallback: OfferedQos,
    track: std::sync::Mutex<SeqTrack>,
    /// This topic's share of the [`Counters`].
    counters: Counters,
    /// `/clock`: its messages set the simulated clock.
    is_clock: bool,
    /// Written to the bag (false: `/clock` read for `--use-sim-time` only).
    record: bool,
}

impl TopicState {
    /// What the topic's publishers offer, from discovery (as rosbag2 writes
    /// `offered_qos_profiles`), else the fallback.
    fn offers(&self, dp: &rustdds::DomainParticipant) -> Vec<OfferedQos> {
        let dds_name = dds::dds_topic_name(&self.name);
        let found: Vec<OfferedQos> = dp
            .discovered_writers()
            .iter()
            .filter(|w| w.publication_topic_data.topic_name == dds_name)
            .map(OfferedQos::from_discovered)
            .collect();
        if found.is_empty() {
            vec![self.fallback.clone()]
        } else {
            found
        }
    }

    /// Announce the channel once (under the track lock, so that no message
    /// of this topic can reach the writer before it).
    fn announce(
        &self,
        t: &mut SeqTrack,
        dp: &rustdds::DomainParticipant,
        tx: &mpsc::Sender<Event>,
    ) {
        if t.announced {
            return;
        }
        t.announced = true;
        let _ = tx.send(Event::Topic {
            index: self.index,
            name: self.name.clone(),
            type_name: self.type_name.clone(),
            offered: self.offers(dp),
        });
    }
}

impl SeqTrack {
    /// Returns (deliver, lost between the last one and this one, sent
    /// before the first one received from this writer).
    fn accept(&mut self, writer: rustdds::GUID, seq: i64) -> (bool, u64, u64) {
        match self.last.get(&writer) {
            Some(&last) if seq <= last => (false, 0, 0),
            Some(&last) => {
                self.last.insert(writer, seq);
                (true, (seq - last - 1) as u64, 0)
            }
            None => {
                self.last.insert(writer, seq);
                (true, 0, (seq - 1).max(0) as u64)
            }
        }
    }
}

/// What every reader task shares.
#[derive(Clone)]
struct Shared {
    dp: rustdds::DomainParticipant,
    tx: mpsc::Sender<Event>,
    counters: Arc<Counters>,
    time: Arc<TimeBase>,
}

fn spawn_readers(
    rt: &tokio::runtime::Handle,
    readers: Vec<RawReader>,
    topic: Arc<TopicState>,
    shared: &Shared,
) {
    for r in readers {
        let shared = shared.clone();
        let topic = Arc::clone(&topic);
        rt.spawn(async move {
            let mut stream = std::pin::pin!(r.as_async_stream());
            let mut batch = Vec::new();
            // the first message: no CPU while the topic is quiet ...
            while let Some(item) = stream.next().await {
                take_sample(item, &topic, &shared, &mut batch);
                // ... then whatever else has arrived (polled with this task's
                // own waker, which the reader keeps for the next message)
                while batch.len() < MAX_BATCH {
                    match futures::poll!(stream.next()) {
                        Poll::Ready(Some(item)) => take_sample(item, &topic, &shared, &mut batch),
                        _ => break,
                    }
                }
                if !batch.is_empty()
                    && shared
                        .tx
                        .send(Event::Messages(std::mem::take(&mut batch)))
                        .is_err()
                {
                    break;
                }
                tokio::time::sleep(BATCH_PAUSE).await;
            }
        });
    }
}

/// Count one sample taken from a reader of `topic` (duplicate, lost before
/// it, sent before we matched) and, unless a duplicate, add it to `batch`
/// with its times ([`TimeBase::times`]).
fn take_sample(
    item: rustdds::dds::ReadResult<rustdds::no_key::DeserializedCacheChange<dds::RawSample>>,
    topic: &TopicState,
    shared: &Shared,
    batch: &mut Vec<Message>,
) {
    let dcc = match item {
        Ok(d) => d,
        Err(e) => {
            log::warn!("read error on {}: {e}", topic.name);
            return;
        }
    };
    let (dp, tx, counters) = (&shared.dp, &shared.tx, &*shared.counters);
    let (deliver, lost, before) = match topic.track.lock() {
        Ok(mut t) => {
            let r = t.accept(dcc.writer_guid, i64::from(dcc.sequence_number));
            if r.0 && topic.record {
                topic.announce(&mut t, dp, tx);
            }
            r
        }
        Err(_) => (true, 0, 0),
    };
    if !topic.record {
        // /clock read for the simulated time only: no channel, no counts
        if deliver {
            let stamp = dds::stamp_ns(&topic.type_name, &dcc.sample.bytes);
            shared.time.times(topic.is_clock, stamp, None);
        }
        return;
    }
    for c in [counters, &topic.counters] {
        c.before_match.fetch_add(before, Ordering::Relaxed);
        if deliver {
            c.lost.fetch_add(lost, Ordering::Relaxed);
            c.received.fetch_add(1, Ordering::Relaxed);
        } else {
            c.duplicates.fetch_add(1, Ordering::Relaxed);
        }
    }
    if !deliver {
        return;
    }
    let source = dcc.source_timestamp().and_then(timestamp_ns);
    let bytes = dcc.sample.bytes;
    let stamp = dds::stamp_ns(&topic.type_name, &bytes);
    let (log_time, publish_time) = shared.time.times(topic.is_clock, stamp, source);
    batch.push(Message {
        index: topic.index,
        log_time,
        publish_time,
        bytes,
    });
}

fn writer_thread(
    mut w: BagWriter<std::io::BufWriter<std::fs::File>>,
    rx: mpsc::Receiver<Event>,
    flush_interval: Duration,
    counters: Arc<Counters>,
) -> Result<crate::writer::WriteSummary, BagError> {
    let mut channels: HashMap<usize, crate::ChannelId> = HashMap::new();
    let mut last_flush = Instant::now();
    let mut dirty = false;
    loop {
        let ev = match rx.recv_timeout(flush_interval) {
            Ok(ev) => Some(ev),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        match ev {
            Some(Event::Topic {
                index,
                name,
                type_name,
                offered,
            }) => {
                let c = w.add_topic(&name, &type_name, &offered)?;
                channels.insert(index, c);
            }
            Some(Event::Messages(batch)) => {
                for m in batch {
                    if let Some(&c) = channels.get(&m.index) {
                        w.write_raw(c, m.log_time, m.publish_time, &m.bytes)?;
                        counters.written.fetch_add(1, Ordering::Relaxed);
                        dirty = true;
                    }
                }
            }
            Some(Event::Stop) => break,
            None => {}
        }
        if dirty && last_flush.elapsed() >= flush_interval {
            w.flush()?;
            dirty = false;
            last_flush = Instant::now();
        }
    }
    // drain what is still queued
    while let Ok(ev) = rx.try_recv() {
        if let Event::Messages(batch) = ev {
            for m in batch {
                if let Some(&c) = channels.get(&m.index) {
                    w.write_raw(c, m.log_time, m.publish_time, &m.bytes)?;
                    counters.written.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    }
    w.finish()
}

fn default_output() -> PathBuf {
    let secs = now_ns() / 1_000_000_000;
    PathBuf::from(format!("bags/rosbag2_{secs}.mcap"))
}

/// Run `bag record`.
pub fn run(a: RecordArgs) -> Result<(), BagError> {
    validate(&a)?;
    // first: the runtime's and the participant's threads inherit it
    if let Err(e) = multirotor_ros::sched::set_this_thread(a.cpu_priority) {
        eprintln!(
            "bag record: cannot set CPU priority {}: {e}",
            a.cpu_priority
        );
    }
    let rt = multirotor_ros::runtime::build(2)
        .map_err(|e| BagError::Dds(format!("cannot start the runtime: {e}")))?;
    rt.block_on(record(a))
}

/// The arguments' values, refused before anything opens.
fn validate(a: &RecordArgs) -> Result<(), BagError> {
    if !(a.flush_interval.is_finite() && a.flush_interval > 0.0) {
        return Err(BagError::Usage("--flush-interval must be positive".into()));
    }
    if a.depth == 0 {
        return Err(BagError::Usage("--depth must be at least 1".into()));
    }
    multirotor_ros::env::poll_interval_ms("--poll-interval", a.poll_interval)
        .map_err(BagError::Usage)?;
    Ok(())
}

async fn record(a: RecordArgs) -> Result<(), BagError> {
    let mut shutdown = Shutdown::new()?;
    let output = a.output.clone().unwrap_or_else(default_output);
    if output.exists() {
        return Err(BagError::Usage(format!(
            "{} exists; choose another -o (a recording never overwrites one)",
            output.display()
        )));
    }
    let options = WriterOptions {
        compression: if a.no_compression {
            None
        } else {
            Some(mcap::Compression::Zstd)
        },
        ..WriterOptions::default()
    };
    let w = BagWriter::create(&output, &options)?;
    let context = RosEnv::from_env()
        .map_err(multirotor_ros::RosError::from)?
        .enclave("/bag_record")
        .context_polled(
            multirotor_ros::env::poll_interval_ms("--poll-interval", a.poll_interval)
                .map_err(BagError::Usage)?,
        )?;
    let dp = context.domain_participant();
    let sub = dp
        .create_subscriber(&rustdds::QosPolicyBuilder::new().build())
        .map_err(|e| BagError::Dds(format!("subscriber: {e}")))?;

    let counters = Arc::new(Counters::default());
    let (tx, rx) = mpsc::channel::<Event>();
    let flush = Duration::from_secs_f64(a.flush_interval);
    let wc = Arc::clone(&counters);
    let writer_priority = a.writer_priority;
    let writer = std::thread::Builder::new()
        .name("bag writer".into())
        .spawn(move || {
            if let Err(e) = multirotor_ros::sched::set_this_thread(writer_priority) {
                eprintln!(
                    "bag record: cannot set the writer's CPU priority {writer_priority}: {e}"
                );
            }
            writer_thread(w, rx, flush, wc)
        })
        .map_err(|e| BagError::Dds(format!("cannot start the writer thread: {e}")))?;

    let time = Arc::new(TimeBase::new(a.use_sim_time));
    let shared = Shared {
        dp: dp.clone(),
        tx: tx.clone(),
        counters: Arc::clone(&counters),
        time: Arc::clone(&time),
    };
    let clock_topic = absolute(topics::CLOCK.name);
    let system = system_topics();
    let wanted: Option<HashSet<String>> = if a.all {
        None
    } else if a.topics.is_empty() {
        Some(system.iter().map(|t| t.name.clone()).collect())
    } else {
        Some(a.topics.iter().map(|t| absolute(t)).collect())
    };
    let rt = tokio::runtime::Handle::current();
    let mut subscribed: HashSet<String> = HashSet::new();
    let mut next_index = 0usize;
    let mut states: Vec<Arc<TopicState>> = Vec::new();
    let mut subscribe = |name: &str,
                         type_name: &str,
                         latched: bool,
                         fallback: QosProfile,
                         record: bool,
                         subscribed: &mut HashSet<String>,
                         states: &mut Vec<Arc<TopicState>>|
     -> Result<(), BagError> {
        let mut readers = vec![dds::reader(
            &dp,
            &sub,
            name,
            type_name,
            &reader_qos(false, a.depth),
        )?];
        if latched {
            readers.push(dds::reader(
                &dp,
                &sub,
                name,
                type_name,
                &reader_qos(true, a.depth),
            )?);
        }
        let topic = Arc::new(TopicState {
            index: next_index,
            name: name.to_string(),
            type_name: type_name.to_string(),
            fallback: fallback.into(),
            track: std::sync::Mutex::new(SeqTrack::default()),
            counters: Counters::default(),
            is_clock: name == clock_topic,
            record,
        });
        next_index += 1;
        spawn_readers(&rt, readers, Arc::clone(&topic), &shared);
        if record {
            states.push(topic);
            subscribed.insert(name.to_string());
            eprintln!("bag record: subscribed to {name} [{type_name}]");
        } else {
            eprintln!(
                "bag record: reading {name} [{type_name}] for the simulated time, not recording it"
            );
        }
        Ok(())
    };
    // The system's topics are known up front: subscribe at once, so that
    // nothing published right after start-up is missed.
    for t in &system {
        if wanted.as_ref().is_none_or(|w| w.contains(&t.name)) {
            subscribe(
                &t.name,
                t.type_name,
                t.latched,
                t.offered.clone(),
                true,
                &mut subscribed,
                &mut states,
            )?;
        }
    }
    if a.use_sim_time && !subscribed.contains(&clock_topic) {
        let c = known(topics::CLOCK);
        subscribe(
            &c.name,
            c.type_name,
            c.latched,
            c.offered,
            false,
            &mut subscribed,
            &mut states,
        )?;
    }
    eprintln!(
        "bag record: writing {} ({})",
        output.display(),
        if a.use_sim_time {
            "simulated time from /clock"
        } else {
            "wall clock"
        }
    );

    let progress = std::io::stderr().is_terminal().then(|| {
        let p = indicatif::ProgressBar::new_spinner();
        p.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {elapsed} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        p
    });
    let start = Instant::now();
    let deadline = a
        .duration
        .map(|d| start + Duration::from_secs_f64(d.max(0.0)));
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    let reason = loop {
        tokio::select! {
            s = shutdown.recv() => break format!("{s:?}"),
            _ = tick.tick() => {
                if deadline.is_some_and(|d| Instant::now() >= d) {
                    break "duration reached".to_string();
                }
                if writer.is_finished() {
                    break "the writer stopped".to_string();
                }
                // discovery: topics not known up front
                let needs_discovery = wanted.as_ref().is_none_or(|w| w.iter().any(|t| !subscribed.contains(t)));
                if needs_discovery {
                    for d in context.discovered_topics() {
                        let (Some(name), Some(ty)) = (dds::ros_topic_name(&d.name), dds::ros_type_name(&d.type_name)) else { continue };
                        if subscribed.contains(&name) || !wanted.as_ref().is_none_or(|w| w.contains(&name)) {
                            continue;
                        }
                        if multirotor_msgs::type_info(&ty).is_none() {
                            eprintln!("bag record: skipping {name}: type {ty} is not known to the bag tools");
                            subscribed.insert(name);
                            continue;
                        }
                        // a topic found later that we may not read (under
                        // SROS2, one outside bag_record's permissions) is
                        // skipped, not the end of the recording
                        if let Err(e) = subscribe(&name, &ty, false, qos::default(), true, &mut subscribed, &mut states) {
                            eprintln!("bag record: skipping {name}: {e}");
                            subscribed.insert(name);
                        }
                    }
                }
                if let Some(p) = &progress {
                    p.set_message(format!(
                        "{} received, {} written",
                        counters.received.load(Ordering::Relaxed),
                        counters.written.load(Ordering::Relaxed)
                    ));
                    p.tick();
                }
            }
        }
    };
    if let Some(p) = progress {
        p.finish_and_clear();
    }
    // let in-flight samples reach the queue, then stop the writer
    tokio::time::sleep(Duration::from_millis(50)).await;
    // topics that got no message are in the bag too, as with rosbag2
    for t in &states {
        if let Ok(mut track) = t.track.lock() {
            t.announce(&mut track, &dp, &tx);
        }
    }
    let _ = tx.send(Event::Stop);
    drop(tx);
    let summary = tokio::task::spawn_blocking(move || writer.join())
        .await
        .map_err(|e| BagError::Dds(format!("writer thread: {e}")))?
        .map_err(|_| BagError::Dds("the writer thread panicked".into()))??;
    let received = counters.received.load(Ordering::Relaxed);
    let written = counters.written.load(Ordering::Relaxed);
    let lost = counters.lost.load(Ordering::Relaxed);
    eprintln!(
        "bag record: stopped ({reason}); received {received}, written {written}, dropped {}, sequence gaps {lost}, sent before we matched {}, duplicates ignored {}; {} topics in {}",
        received.saturating_sub(written),
        counters.before_match.load(Ordering::Relaxed),
        counters.duplicates.load(Ordering::Relaxed),
        summary.topics.len(),
        output.display()
    );
    if !a.use_sim_time
        && states
            .iter()
            .any(|s| s.is_clock && s.counters.received.load(Ordering::Relaxed) > 0)
    {
        eprintln!(
            "bag record: note: /clock was published, so the header stamps are likely simulated time \
             while the log times are the wall clock; record such a run with --use-sim-time"
        );
    }
    for t in &summary.topics {
        let gaps = states
            .iter()
            .find(|s| s.name == t.name)
            .map(|s| s.counters.lost.load(Ordering::Relaxed))
            .unwrap_or(0);
        eprintln!(
            "  {:24} {:>8} [{}] sequence gaps {gaps}",
            t.name, t.message_count, t.type_name
        );
    }
    if let Some(path) = &a.stats {
        let load = |c: &Counters| {
            serde_json::json!({
                "received": c.received.load(Ordering::Relaxed),
                "lost": c.lost.load(Ordering::Relaxed),
                "duplicates": c.duplicates.load(Ordering::Relaxed),
                "before_match": c.before_match.load(Ordering::Relaxed),
            })
        };
        let per_topic: serde_json::Map<String, serde_json::Value> = states
            .iter()
            .map(|s| {
                let mut v = load(&s.counters);
                v["type"] = s.type_name.clone().into();
                v["written"] = summary
                    .topics
                    .iter()
                    .find(|t| t.name == s.name)
                    .map(|t| t.message_count)
                    .unwrap_or(0)
                    .into();
                (s.name.clone(), v)
            })
            .collect();
        let mut total = load(&counters);
        total["written"] = written.into();
        total["topics"] = per_topic.into();
        total["output"] = output.display().to_string().into();
        std::fs::write(path, format!("{total:#}\n")).map_err(|e| BagError::io(path, e))?;
    }
    drop(sub);
    drop(context);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        record: RecordArgs,
    }

    fn args(list: &[&str]) -> RecordArgs {
        use clap::Parser;
        Cli::parse_from(std::iter::once("record").chain(list.iter().copied())).record
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn simulated_time_follows_clock_and_plausible_stamps() {
        let tb = TimeBase::new(true);
        // before any /clock: 0, and a stamp near it is its own time
        assert_eq!(tb.times(false, None, Some(5)), (0, 0));
        assert_eq!(tb.times(false, Some(0), None), (0, 0));
        // /clock sets it; a state stamped after it is logged at its stamp and
        // carries the clock on, so a message without a header lands there
        assert_eq!(tb.times(true, Some(100 * MS), None), (100 * MS, 100 * MS));
        assert_eq!(tb.times(false, Some(103 * MS), None), (103 * MS, 103 * MS));
        assert_eq!(tb.times(false, None, None), (103 * MS, 103 * MS));
        // a command answering an older state, or an allocation republished
        // with its stamp of long ago: its stamp, the clock stays
        assert_eq!(tb.times(false, Some(102 * MS), None), (102 * MS, 102 * MS));
        assert_eq!(tb.times(false, Some(MS), None), (MS, MS));
        assert_eq!(tb.times(false, None, None), (103 * MS, 103 * MS));
        // a stamp just under a second ahead moves it; one further does not
        assert_eq!(
            tb.times(false, Some(1_100 * MS), None),
            (1_100 * MS, 1_100 * MS)
        );
        assert_eq!(
            tb.times(false, Some(2_101 * MS), None),
            (1_100 * MS, 1_100 * MS)
        );
        assert_eq!(tb.times(true, Some(103 * MS), None), (103 * MS, 103 * MS));
        // a wall-clock stamp is no simulated time: logged at the clock,
        // which it does not move
        let wall = 1_700_000_000 * 1_000 * MS;
        assert_eq!(tb.times(false, Some(wall), None), (103 * MS, 103 * MS));
        assert_eq!(tb.times(false, None, None), (103 * MS, 103 * MS));
        // /clock is the simulated time, also going back (a restart)
        assert_eq!(tb.times(true, Some(10 * MS), None), (10 * MS, 10 * MS));
        assert_eq!(tb.times(false, None, None), (10 * MS, 10 * MS));
    }

    #[test]
    fn wall_clock_logs_receive_time_and_publishes_the_source_timestamp() {
        let tb = TimeBase::new(false);
        let before = now_ns();
        let (log, publish) = tb.times(false, Some(3 * MS), Some(before - 7 * MS));
        assert!(log >= before && log < before + 1_000 * MS);
        assert_eq!(publish, before - 7 * MS);
        let (log, publish) = tb.times(true, Some(3 * MS), None);
        assert!(log >= before);
        assert_eq!(publish, log);
    }

    #[test]
    fn dds_timestamps_convert_to_ns() {
        let t = rustdds::Timestamp::from_ticks((1_700_000_000u64 << 32) | (1u64 << 31));
        assert_eq!(timestamp_ns(t), Some(1_700_000_000_500_000_000));
        assert_eq!(timestamp_ns(rustdds::Timestamp::INVALID), None);
        let args = args(&["--use-sim-time"]);
        assert!(args.use_sim_time);
    }

    #[test]
    fn the_poll_interval_defaults_to_1_ms_and_is_bounded() {
        assert_eq!(args(&[]).poll_interval, 1.0);
        assert!(validate(&args(&[])).is_ok());
        assert!(validate(&args(&["--poll-interval", "0"])).is_ok());
        for bad in ["-1", "101", "NaN", "inf"] {
            let e = validate(&args(&[&format!("--poll-interval={bad}")])).unwrap_err();
            assert!(e.to_string().contains("--poll-interval"), "{bad}: {e}");
        }
        let e = validate(&args(&["--flush-interval", "0"])).unwrap_err();
        assert!(e.to_string().contains("--flush-interval"), "{e}");
    }
}
