//! The transport's own ceiling: a plain RustDDS ping-pong between this
//! process and a child `loop_bench pong`, of a message as large as the
//! plant's `state` (its CDR), reliable, volatile, keep-last 10 (the nodes'
//! QoS). One round trip = one DDS hop each way, as a control step has (state
//! out, motor_command back), without any node, ros2-client or recorder: the
//! loop cannot beat it, and its steps/s as a ratio to `round_trips_per_s`
//! says how much of the transport's speed the loop keeps.

use std::{
    path::Path,
    process::ExitCode,
    time::{Duration, Instant},
};

use futures::StreamExt;
use multirotor_ros::{sched::CpuSet, BoxError};
use rustdds::{
    no_key::{DataReader, DataWriter},
    policy, CDRDeserializerAdapter, CDRSerializerAdapter, DomainParticipant, QosPolicies,
    QosPolicyBuilder, TopicKind,
};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::stats::{summary_us, Percentiles};

/// The message: an opaque payload.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Blob {
    pub seq: u64,
    pub data: Vec<u8>,
}

const PING: &str = "loop_bench_ping";
const PONG: &str = "loop_bench_pong";
const TYPE: &str = "loop_bench::Blob";

fn qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .durability(policy::Durability::Volatile)
        .history(policy::History::KeepLast { depth: 10 })
        .build()
}

type Writer = DataWriter<Blob, CDRSerializerAdapter<Blob>>;
type Reader = DataReader<Blob, CDRDeserializerAdapter<Blob>>;

fn endpoints(
    domain: u16,
    out: &str,
    inp: &str,
) -> Result<(DomainParticipant, Writer, Reader), BoxError> {
    let dp = DomainParticipant::new(domain)?;
    let q = qos();
    let t_out = dp.create_topic(out.into(), TYPE.into(), &q, TopicKind::NoKey)?;
    let t_in = dp.create_topic(inp.into(), TYPE.into(), &q, TopicKind::NoKey)?;
    let w = dp
        .create_publisher(&q)?
        .create_datawriter_no_key::<Blob, CDRSerializerAdapter<Blob>>(&t_out, None)?;
    let r = dp
        .create_subscriber(&q)?
        .create_datareader_no_key::<Blob, CDRDeserializerAdapter<Blob>>(&t_in, None)?;
    Ok((dp, w, r))
}

/// `loop_bench pong`: answer every ping with the same message, until killed.
pub fn pong(domain: u16) -> ExitCode {
    let run = async {
        let (_dp, w, r) = endpoints(domain, PONG, PING)?;
        let mut stream = r.async_sample_stream();
        while let Some(s) = stream.next().await {
            if let Ok(s) = s {
                w.async_write(s.into_value(), None).await?;
            }
        }
        Ok::<(), BoxError>(())
    };
    match futures::executor::block_on(run) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("loop_bench pong: {e}");
            ExitCode::FAILURE
        }
    }
}

#[derive(Debug, Clone)]
pub struct PingPong {
    pub bytes: usize,
    pub round_trips: u64,
    pub round_trips_per_s: f64,
    pub rtt: Option<Percentiles>,
}

impl PingPong {
    pub fn to_json(&self) -> Value {
        json!({
            "message_bytes": self.bytes,
            "round_trips": self.round_trips,
            "round_trips_per_s": self.round_trips_per_s,
            "p50_us": self.rtt.map(|p| p.p50),
            "p99_us": self.rtt.map(|p| p.p99),
            "max_us": self.rtt.map(|p| p.max),
        })
    }
}

/// The CDR size of a hexa `state` as the plant publishes it.
fn state_bytes() -> usize {
    let st = multirotor_model::State::at_rest([0.0; 3], [0.0, 0.0, 3.0]);
    let m = multirotor_ros::convert::state_msg(1.0, &st, &[5233.8; 6]);
    multirotor_msgs::to_cdr_bytes(&m).map_or(256, |b| b.len())
}

/// Ping-pong `n` round trips (after `warmup`) with a child `loop_bench pong`
/// (`exe`) on `domain`; both sides on `cpus` when given (placed like the
/// loop, [`crate::placement`]).
pub async fn measure(
    exe: &Path,
    domain: u16,
    warmup: u64,
    n: u64,
    log_dir: &Path,
    cpus: Option<CpuSet>,
) -> Result<PingPong, BoxError> {
    let log = std::fs::File::create(log_dir.join("pong.log"))?;
    let mut command = std::process::Command::new(exe);
    command
        .args(["pong", "--domain", &domain.to_string()])
        .stdout(log.try_clone()?)
        .stderr(log);
    if let Some(set) = cpus {
        set.pin_child(&mut command);
    }
    let mut child = command.spawn()?;
    // the ping side on a thread of its own, on `cpus`, with its own runtime:
    // its DDS participant's threads inherit the affinity
    let ping_thread = std::thread::spawn(move || -> Result<PingPong, String> {
        if let Some(set) = cpus {
            set.apply_to_this_thread()
                .map_err(|e| format!("ping-pong: cannot move to CPU {set}: {e}"))?;
        }
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| format!("ping-pong: runtime: {e}"))?;
        rt.block_on(ping(domain, warmup, n))
            .map_err(|e| e.to_string())
    });
    let result = tokio::task::spawn_blocking(move || ping_thread.join()).await;
    let _ = child.kill();
    let _ = child.wait();
    match result {
        Ok(Ok(r)) => Ok(r?),
        _ => Err("ping-pong: the ping thread panicked".into()),
    }
}

async fn ping(domain: u16, warmup: u64, n: u64) -> Result<PingPong, BoxError> {
    let (_dp, w, r) = endpoints(domain, PING, PONG)?;
    let empty = multirotor_msgs::to_cdr_bytes(&Blob {
        seq: 0,
        data: vec![],
    })?
    .len();
    let bytes = state_bytes().max(empty);
    let data = vec![0u8; bytes - empty];
    let mut stream = r.async_sample_stream();
    // until the pong answers (both directions matched)
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut seq = 0u64;
    'matched: loop {
        if Instant::now() > deadline {
            return Err("ping-pong: no answer from loop_bench pong in 30 s".into());
        }
        seq += 1;
        w.async_write(
            Blob {
                seq,
                data: data.clone(),
            },
            None,
        )
        .await?;
        let wait = tokio::time::sleep(Duration::from_millis(100));
        tokio::pin!(wait);
        loop {
            tokio::select! {
                _ = &mut wait => continue 'matched,
                s = stream.next() => match s {
                    Some(Ok(s)) if s.value().seq == seq => break 'matched,
                    Some(_) => {}
                    None => return Err("ping-pong: reader closed".into()),
                },
            }
        }
    }
    let mut rtts = Vec::with_capacity(n as usize);
    let mut started = Instant::now();
    for i in 0..(warmup + n) {
        if i == warmup {
            started = Instant::now();
        }
        seq += 1;
        let t0 = Instant::now();
        w.async_write(
            Blob {
                seq,
                data: data.clone(),
            },
            None,
        )
        .await?;
        loop {
            match tokio::time::timeout(Duration::from_secs(5), stream.next()).await {
                Err(_) => return Err(format!("ping-pong: no answer to ping {seq} in 5 s").into()),
                Ok(None) => return Err("ping-pong: reader closed".into()),
                Ok(Some(Ok(s))) if s.value().seq == seq => break,
                Ok(Some(_)) => {}
            }
        }
        if i >= warmup {
            rtts.push(t0.elapsed().as_nanos() as i64);
        }
    }
    let wall = started.elapsed().as_secs_f64();
    Ok(PingPong {
        bytes,
        round_trips: n,
        round_trips_per_s: n as f64 / wall.max(1e-9),
        rtt: summary_us(&rtts),
    })
}
