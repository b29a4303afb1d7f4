//! Following the loop over one window: the observer's view of `state` and
//! `motor_command`, paired by step, and the CPU of every process.

use std::{
    collections::HashMap,
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use multirotor_msgs::{builtin_interfaces::Time, msg};
use multirotor_procs::Child;
use multirotor_ros::{BoxError, MessageInfo, Subscription};

use crate::config::{BenchArgs, Config};
use crate::cpu;
use crate::report::{ProcCpu, RunResult};
use crate::stats;

/// The plant's control period (its default `control_period`), in ns: a
/// state's header stamp divided by it is the step index.
const PERIOD_NS: i64 = 1_000_000;

/// The step index of a header stamp.
pub fn step_index(stamp: &Time) -> i64 {
    (stamp.to_nanos() + PERIOD_NS / 2).div_euclid(PERIOD_NS)
}

/// A message's DDS source timestamp (ns since the epoch), else now.
fn source_ns(info: &MessageInfo) -> i64 {
    info.source_timestamp()
        .map(|t| t.to_nanos())
        .unwrap_or_else(now_ns)
}

pub fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// How long the observer pauses between batches of messages (its reader
/// histories hold 4096 messages).
const OBSERVER_PAUSE: Duration = Duration::from_millis(2);

/// What the observer has seen so far.
struct Follow<'a> {
    steps: i64,
    warmup: i64,
    pids: &'a [(String, u32)],
    /// The first step of the window (set by the first command).
    k0: Option<i64>,
    window: Option<Window>,
    state_src: HashMap<i64, i64>,
    command_src: HashMap<i64, i64>,
    last_progress: Instant,
}

/// The end of the window: the last step, when, and the CPU samples.
type End = (i64, Instant, i64, Vec<(String, u32, cpu::Sample)>);

impl Follow<'_> {
    fn on_state(&mut self, m: &msg::MultirotorState, info: &MessageInfo) -> Option<End> {
        self.last_progress = Instant::now();
        let k = step_index(&m.header.stamp);
        let k0 = self.k0?;
        if k < k0 {
            return None;
        }
        self.state_src.entry(k).or_insert_with(|| source_ns(info));
        if self.window.is_none() {
            self.window = Some(Window {
                k_start: k,
                at: Instant::now(),
                at_ns: now_ns(),
                cpu: sample_all(self.pids),
            });
        }
        (k >= k0 + self.steps).then(|| (k, Instant::now(), now_ns(), sample_all(self.pids)))
    }

    fn on_command(&mut self, m: &msg::MotorSpeeds, info: &MessageInfo) {
        let k = step_index(&m.header.stamp);
        self.k0.get_or_insert(k + self.warmup);
        self.command_src.entry(k).or_insert_with(|| source_ns(info));
    }
}

/// The window being measured: where it started.
struct Window {
    k_start: i64,
    at: Instant,
    at_ns: i64,
    cpu: Vec<(String, u32, cpu::Sample)>,
}

fn sample_all(pids: &[(String, u32)]) -> Vec<(String, u32, cpu::Sample)> {
    pids.iter()
        .filter_map(|(n, pid)| cpu::sample(*pid).map(|s| (n.clone(), *pid, s)))
        .collect()
}

/// Follow the loop until the window is done; the result (recorder figures
/// still to fill in) and the window in ns since the epoch.
pub async fn measure(
    a: &BenchArgs,
    (config, domain): (Config, u16),
    states: &mut Subscription<msg::MultirotorState>,
    commands: &mut Subscription<msg::MotorSpeeds>,
    nodes: &mut [Child],
    recorder: &[Child],
) -> Result<(RunResult, (i64, i64)), BoxError> {
    let steps = i64::try_from(a.steps.max(1))?;
    let warmup = i64::try_from(a.warmup)?;
    let mut pids: Vec<(String, u32)> = nodes
        .iter()
        .chain(recorder)
        .filter_map(|p| Some((p.name().to_string(), p.id()?)))
        .collect();
    pids.push(("observer".to_string(), std::process::id()));

    let mut f = Follow {
        steps,
        warmup,
        pids: &pids,
        k0: None,
        window: None,
        state_src: HashMap::new(),
        command_src: HashMap::new(),
        last_progress: Instant::now(),
    };
    let mut check = tokio::time::interval(Duration::from_millis(100));
    let started = Instant::now();
    let end = 'run: loop {
        tokio::select! {
            Some((m, info)) = states.recv_with_info() => {
                if let Some(end) = f.on_state(&m, &info) {
                    break 'run end;
                }
            }
            Some((m, info)) = commands.recv_with_info() => f.on_command(&m, &info),
            (i, status) = multirotor_procs::first_exit(nodes) => {
                let status = status.map_or_else(|e| e.to_string(), |s| s.to_string());
                let p = &nodes[i];
                return Err(format!("{} exited early ({status}); its log:\n{}", p.name(), p.tail(20)).into());
            }
            _ = check.tick() => {
                let limit = if f.k0.is_some() { 10 } else { 30 };
                if f.last_progress.elapsed() > Duration::from_secs(limit) || (f.k0.is_none() && started.elapsed() > Duration::from_secs(limit)) {
                    return Err(format!(
                        "no progress for {limit} s ({}); logs: {}",
                        if f.k0.is_none() { "no motor_command yet" } else { "no state" },
                        nodes.first().map(|p| p.log().display().to_string()).unwrap_or_default()
                    ).into());
                }
                continue;
            }
        }
        // Take what else has arrived, then pause: the observer wakes about
        // once per OBSERVER_PAUSE for a batch instead of once per message,
        // and so takes less of the CPU the loop is measured on. Its figures
        // come from the DDS source timestamps, which batching leaves as they
        // are.
        while let Some((m, info)) = commands.try_recv_with_info() {
            f.on_command(&m, &info);
        }
        while let Some((m, info)) = states.try_recv_with_info() {
            if let Some(end) = f.on_state(&m, &info) {
                break 'run end;
            }
        }
        tokio::time::sleep(OBSERVER_PAUSE).await;
    };
    let Follow {
        window,
        state_src,
        mut command_src,
        ..
    } = f;
    let (k_end, end_at, end_ns, end_cpu) = end;
    // the last commands may reach us after the last state
    let drain = tokio::time::sleep(Duration::from_millis(100));
    tokio::pin!(drain);
    loop {
        tokio::select! {
            _ = &mut drain => break,
            Some((m, info)) = commands.recv_with_info() => {
                command_src.entry(step_index(&m.header.stamp)).or_insert_with(|| source_ns(&info));
            }
        }
    }
    let w = window.ok_or("no window")?;
    let wall = (end_at - w.at).as_secs_f64();
    let mut latencies = Vec::new();
    let mut periods = Vec::new();
    let mut unpaired = 0;
    let mut dump = String::new();
    for k in w.k_start..k_end {
        let Some(s) = state_src.get(&k) else { continue };
        match command_src.get(&k) {
            Some(c) => {
                latencies.push(c - s);
                if a.dump_latencies.is_some() {
                    dump += &format!("{k},{:.1}\n", (c - s) as f64 / 1e3);
                }
            }
            None => unpaired += 1,
        }
        if let Some(next) = state_src.get(&(k + 1)) {
            periods.push(next - s);
        }
    }
    if let Some(dir) = &a.dump_latencies {
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join(format!("{}-{domain}.csv", config.key())), dump)?;
    }
    let first = state_src.get(&w.k_start).copied().unwrap_or(w.at_ns);
    let last = state_src.get(&k_end).copied().unwrap_or(end_ns);
    let measured = k_end - w.k_start;
    let mut cpu = Vec::new();
    for (name, pid, s0) in &w.cpu {
        if let Some((_, _, s1)) = end_cpu.iter().find(|(_, p, _)| p == pid) {
            let (total, threads) = cpu::usage(s0, s1, wall);
            cpu.push(ProcCpu {
                name: name.clone(),
                total,
                threads,
                cpus_allowed: s1.cpus_allowed.clone(),
            });
        }
    }
    Ok((
        RunResult {
            config,
            domain,
            steps: measured,
            wall,
            steps_per_s: measured as f64 / ((last - first) as f64 / 1e9).max(1e-9),
            latency: stats::summary_us(&latencies),
            step: stats::summary_us(&periods),
            unpaired,
            recorder: None,
            cpu,
            load_before: None,
            secured: false,
        },
        (w.at_ns, end_ns),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_indices() {
        assert_eq!(step_index(&Time::from_nanos(0)), 0);
        assert_eq!(step_index(&Time::from_nanos(1_000_000)), 1);
        assert_eq!(step_index(&Time::from_nanos(2_999_999)), 3);
        assert_eq!(step_index(&Time::from_nanos(12_000_000_000)), 12_000);
    }
}
