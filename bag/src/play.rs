//! `bag play`: republish a bag onto DDS with its original timing (log time
//! differences, scaled by `--rate`), like `ros2 bag play`. The bytes go out
//! as recorded; each topic is offered with the QoS recorded in
//! `offered_qos_profiles` (a latched topic stays latched).

use std::{
    collections::{BTreeMap, HashSet},
    io::IsTerminal,
    path::PathBuf,
    sync::{
        atomic::{AtomicBool, Ordering},
        Arc,
    },
    time::{Duration, Instant},
};

use multirotor_ros::{qos, RosEnv, Shutdown};
use ros2_client::qos::History;
use rustdds::StatusEvented;

use crate::{
    dds::{self, RawSample, RawWriter},
    read_bag,
    reader::absolute,
    schema::parse_qos_profiles,
    BagError,
};

/// `bag play` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct PlayArgs {
    pub file: PathBuf,
    /// Speed factor (2 = twice as fast).
    #[arg(short, long, default_value_t = 1.0)]
    pub rate: f64,
    /// Start again from the beginning at the end.
    #[arg(short, long = "loop")]
    pub loop_: bool,
    /// Only these topics.
    #[arg(long, num_args = 1..)]
    pub topics: Vec<String>,
    /// Wait (up to --wait-timeout s) until every topic has a matched
    /// subscription before playing (or, once some have, until no new match
    /// has come for 1 s).
    #[arg(long)]
    pub wait_for_subscribers: bool,
    #[arg(long, default_value_t = 10.0)]
    pub wait_timeout: f64,
    /// Sleep this long (s) after creating the publishers, before the first message.
    #[arg(long, default_value_t = 0.5)]
    pub delay: f64,
}

/// Run `bag play`.
pub fn run(a: PlayArgs) -> Result<(), BagError> {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        return Err(BagError::Usage("--rate must be positive".into()));
    }
    if !(a.delay.is_finite()
        && a.delay >= 0.0
        && a.wait_timeout.is_finite()
        && a.wait_timeout >= 0.0)
    {
        return Err(BagError::Usage(
            "--delay and --wait-timeout must be ≥ 0".into(),
        ));
    }
    let bag = read_bag(&a.file)?;
    let only: Option<HashSet<String>> =
        (!a.topics.is_empty()).then(|| a.topics.iter().map(|t| absolute(t)).collect());

    let rt = multirotor_ros::runtime::build(1)
        .map_err(|e| BagError::Dds(format!("cannot start the runtime: {e}")))?;
    let stop = Arc::new(AtomicBool::new(false));
    let stop_signal = Arc::clone(&stop);
    let _guard = rt.enter();
    let mut shutdown = Shutdown::new()?;
    rt.spawn(async move {
        let s = shutdown.recv().await;
        eprintln!("bag play: {s:?}, stopping");
        stop_signal.store(true, Ordering::Relaxed);
    });

    let context = RosEnv::from_env()
        .map_err(multirotor_ros::RosError::from)?
        .enclave("/bag_play")
        .context()?;
    let dp = context.domain_participant();
    let publisher = dp
        .create_publisher(&rustdds::QosPolicyBuilder::new().build())
        .map_err(|e| BagError::Dds(format!("publisher: {e}")))?;
    let mut writers: BTreeMap<u16, (String, RawWriter)> = BTreeMap::new();
    for t in bag.topics.values() {
        if only.as_ref().is_some_and(|o| !o.contains(&t.topic)) {
            continue;
        }
        if t.message_encoding != "cdr" {
            eprintln!(
                "bag play: skipping {}: encoding {}",
                t.topic, t.message_encoding
            );
            continue;
        }
        let offered = t
            .metadata
            .get("offered_qos_profiles")
            .map(|y| parse_qos_profiles(y))
            .transpose()?
            .and_then(|p| p.into_iter().next())
            .unwrap_or_else(qos::default);
        // history does not affect matching; keep enough for the rate
        let depth = match offered.history {
            History::KeepLast { depth } => depth.max(1),
            History::KeepAll => qos::DEFAULT_DEPTH,
        };
        let q = offered.history(History::KeepLast { depth });
        match dds::writer(&dp, &publisher, &t.topic, &t.type_name, &q) {
            Ok(w) => {
                writers.insert(t.id, (t.topic.clone(), w));
            }
            Err(e) => eprintln!("bag play: skipping {}: {e}", t.topic),
        }
    }
    if writers.is_empty() {
        return Err(BagError::Usage(format!(
            "{}: no topic to play",
            a.file.display()
        )));
    }
    if a.wait_for_subscribers {
        let until = Instant::now() + Duration::from_secs_f64(a.wait_timeout);
        // Wait for every topic to match, but once some have and no new
        // match came for a second, the others have no subscriber: go.
        let mut matched: BTreeMap<u16, i32> = BTreeMap::new();
        let mut last_change = Instant::now();
        loop {
            for (id, (_, w)) in &writers {
                while let Some(st) = w.try_recv_status() {
                    if let rustdds::dds::statusevents::DataWriterStatus::PublicationMatched {
                        current,
                        ..
                    } = st
                    {
                        matched.insert(*id, current.count());
                        last_change = Instant::now();
                    }
                }
            }
            let missing: Vec<&str> = writers
                .iter()
                .filter(|(id, _)| matched.get(id).copied().unwrap_or(0) <= 0)
                .map(|(_, (n, _))| n.as_str())
                .collect();
            let some = missing.len() < writers.len();
            if missing.is_empty() {
                break;
            }
            if some && last_change.elapsed() >= Duration::from_secs(1) {
                eprintln!("bag play: no subscriber on {}", missing.join(", "));
                break;
            }
            if Instant::now() >= until || stop.load(Ordering::Relaxed) {
                eprintln!(
                    "bag play: no subscriber on {} (playing anyway)",
                    missing.join(", ")
                );
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    std::thread::sleep(Duration::from_secs_f64(a.delay));

    let messages: Vec<_> = {
        let mut m: Vec<_> = bag
            .messages
            .iter()
            .filter(|m| writers.contains_key(&m.channel))
            .collect();
        m.sort_by_key(|m| m.log_time); // stable: file order among equal times
        m
    };
    let Some(first) = messages.first().map(|m| m.log_time) else {
        return Err(BagError::Usage("no message to play".into()));
    };
    let progress = std::io::stderr().is_terminal().then(|| {
        let p = indicatif::ProgressBar::new(messages.len() as u64);
        p.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed}<{eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        p
    });
    let mut published = 0u64;
    let mut failed = 0u64;
    'outer: loop {
        let t0 = Instant::now();
        if let Some(p) = &progress {
            p.set_position(0);
        }
        for m in &messages {
            if stop.load(Ordering::Relaxed) {
                break 'outer;
            }
            let at = t0 + Duration::from_secs_f64((m.log_time - first) as f64 * 1e-9 / a.rate);
            let now = Instant::now();
            if at > now {
                std::thread::sleep(at - now);
            }
            let Some((topic, w)) = writers.get(&m.channel) else {
                continue;
            };
            match w.write(
                RawSample {
                    bytes: m.data.clone(),
                },
                None,
            ) {
                Ok(()) => published += 1,
                Err(e) => {
                    failed += 1;
                    if failed <= 5 {
                        eprintln!("bag play: cannot publish on {topic}: {e}");
                    }
                }
            }
            if let Some(p) = &progress {
                p.inc(1);
            }
        }
        if !a.loop_ {
            break;
        }
    }
    if let Some(p) = progress {
        p.finish_and_clear();
    }
    // let reliable readers catch up before the writers go away
    for (_, w) in writers.values() {
        let _ = w.wait_for_acknowledgments(Duration::from_secs(2));
    }
    eprintln!(
        "bag play: published {published} messages on {} topics{}",
        writers.len(),
        if failed > 0 {
            format!(", {failed} failed")
        } else {
            String::new()
        }
    );
    drop(writers);
    drop(publisher);
    drop(context);
    Ok(())
}
