//! `loop_bench`: how fast the closed loop runs over DDS.
//!
//! Runs `plant_node` (`mode:=lockstep`), `allocator_node` and
//! `stabilizer_node` with `bag record` recording every topic of the system,
//! for `--steps` control steps after `--warmup` steps, in two
//! configurations, alternating when `--repeat` > 1:
//!
//! - **three processes**: the release binaries next to this one, as the
//!   main job starts them (each on its own two-thread tokio runtime);
//! - **one process**: the same three nodes as three tasks on one tokio
//!   runtime (`--workers` threads) of a child `loop_bench one-process`,
//!   each with its own DDS participant, talking over DDS loopback.
//!
//! An observer in this process (its own participant) subscribes to `state`
//! and `motor_command` and measures, over the window of `--steps` steps:
//!
//! - **control steps/s**: steps per wall second between the first and the
//!   last state of the window, from the plant's DDS source timestamps;
//! - **state→command latency**: for each step, the source timestamp of the
//!   `motor_command` minus that of the `state` with the same header stamp,
//!   i.e. from the plant's `publish(state)` to the stabilizer's
//!   `publish(motor_command)`: the plant's write, the loopback hop, the
//!   stabilizer's DDS reader, its tokio wake-ups and the feedback law. It
//!   does not depend on when the observer itself gets the messages;
//! - **control step**: from one state's publication to the next one's,
//!   i.e. the latency above plus the command's way back, the plant taking it
//!   and the RK4 steps of one control period (its mean is 1/(steps/s));
//! - **recorder messages/s**: messages in the bag whose log time (the
//!   recorder's receive time) falls within the window, per wall second,
//!   and the recorder's own received/written/dropped counts for the run;
//! - **CPU**: utime + stime from `/proc/PID/stat` over the window divided
//!   by its wall time (1.0 = one core), per process, and per thread name
//!   for the one-process node.
//!
//! Every run uses its own `ROS_DOMAIN_ID` (`--domain-base` + run index) so
//! that participants of one run never meet those of another. Must run
//! inside `scripts/netns`; `scripts/bench_loop.sh` builds and runs it there.

mod cpu;
mod stats;

use std::{
    collections::HashMap,
    fs::File,
    path::{Path, PathBuf},
    process::{Child, Command, ExitCode, Stdio},
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use clap::{Parser, Subcommand, ValueEnum};
use multirotor_model::FrameKind;
use multirotor_msgs::{builtin_interfaces::Time, msg};
use multirotor_ros::{qos, topics, BoxError, MessageInfo, NodeBuilder, RosArgs, RosEnv};
use ros2_client::qos::History;
use serde_json::{json, Value};
use stats::Percentiles;

/// The plant's control period (its default `control_period`), in ns: a
/// state's header stamp divided by it is the step index.
const PERIOD_NS: i64 = 1_000_000;
/// The targets of the issue: 5× real time at 1 kHz, and p99 ≤ 1 ms.
const TARGET_STEPS_PER_S: f64 = 5_000.0;
const TARGET_P99_US: f64 = 1_000.0;

#[derive(Parser, Debug)]
#[command(
    name = "loop_bench",
    version,
    about = "Speed of the lockstep loop over DDS: the three nodes as three processes and as one process, \
             with the recorder (run inside scripts/netns)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    bench: BenchArgs,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// Run plant_node (lockstep), allocator_node and stabilizer_node in this
    /// one process until SIGINT/SIGTERM (the benchmark starts it).
    #[command(hide = true)]
    OneProcess {
        #[arg(long, default_value = "hexa")]
        frame: FrameKind,
        #[arg(long, default_value_t = 2)]
        workers: usize,
    },
}

#[derive(clap::Args, Debug, Clone)]
struct BenchArgs {
    /// Control steps measured per run (after the warm-up).
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Control steps after the first motor command before measuring.
    #[arg(long, default_value_t = 1_000)]
    warmup: u64,
    /// Runs of each configuration, alternating; the table shows the best run and the spread.
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// quad, hexa or octo.
    #[arg(long, default_value = "hexa")]
    frame: FrameKind,
    /// Worker threads of the one-process configuration's tokio runtime (each node binary has 2).
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Only this configuration.
    #[arg(long, value_enum)]
    only: Option<Config>,
    /// Without `bag record`.
    #[arg(long)]
    no_record: bool,
    /// ROS_DOMAIN_ID of the first run; run i uses this + i.
    #[arg(long, default_value_t = 40)]
    domain_base: u16,
    /// Where the nodes' and the recorder's logs go (default: a new folder under the temp dir).
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// Keep the recorded bags in the log folder.
    #[arg(long)]
    keep_bags: bool,
    /// Print the results as JSON on stdout (the table goes to stderr).
    #[arg(long)]
    json: bool,
}

/// How the three nodes are run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Config {
    /// Three processes: the node binaries.
    Separate,
    /// One process: three tokio tasks, three participants.
    OneProcess,
}

impl Config {
    fn label(self) -> &'static str {
        match self {
            Config::Separate => "three processes",
            Config::OneProcess => "one process",
        }
    }
    fn key(self) -> &'static str {
        match self {
            Config::Separate => "separate",
            Config::OneProcess => "one_process",
        }
    }
}

/// The ROS arguments each node gets, in both configurations.
fn node_ros_args(node: &str, frame: FrameKind) -> Vec<String> {
    let frame = format!("frame:={}", frame.name());
    let v: Vec<&str> = match node {
        "plant_node" => vec![
            "--ros-args",
            "-p",
            &frame,
            "-p",
            "mode:=lockstep",
            "-p",
            "lockstep_timeout:=0.05",
        ],
        "allocator_node" => vec!["--ros-args", "-p", &frame],
        _ => vec!["--ros-args"],
    };
    v.into_iter().map(String::from).collect()
}

const NODES: [&str; 3] = ["plant_node", "allocator_node", "stabilizer_node"];

/// A child process with its log.
struct Proc {
    name: String,
    child: Child,
    log: PathBuf,
}

fn spawn(
    exe: &Path,
    name: &str,
    args: &[String],
    domain: u16,
    log_dir: &Path,
) -> Result<Proc, BoxError> {
    let log = log_dir.join(format!("{name}.log"));
    let out = File::create(&log).map_err(|e| format!("cannot create {}: {e}", log.display()))?;
    let err = out.try_clone()?;
    let child = Command::new(exe)
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    Ok(Proc {
        name: name.to_string(),
        child,
        log,
    })
}

fn interrupt(p: &Proc) {
    if let Ok(pid) = i32::try_from(p.child.id()) {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid),
            nix::sys::signal::Signal::SIGINT,
        );
    }
}

/// SIGINT, then up to `grace`, then SIGKILL. Returns a line per process.
async fn stop(procs: &mut [Proc], grace: Duration) -> Vec<String> {
    for p in procs.iter() {
        interrupt(p);
    }
    let deadline = Instant::now() + grace;
    let mut lines = Vec::new();
    for p in procs.iter_mut() {
        loop {
            match p.child.try_wait() {
                Ok(Some(status)) => {
                    lines.push(format!("{}: {status}", p.name));
                    break;
                }
                Ok(None) if Instant::now() < deadline => {
                    tokio::time::sleep(Duration::from_millis(20)).await
                }
                _ => {
                    let _ = p.child.kill();
                    let _ = p.child.wait();
                    lines.push(format!("{}: killed after {grace:?}", p.name));
                    break;
                }
            }
        }
    }
    lines
}

fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// The step index of a header stamp.
fn step_index(stamp: &Time) -> i64 {
    (stamp.to_nanos() + PERIOD_NS / 2).div_euclid(PERIOD_NS)
}

/// A message's DDS source timestamp (ns since the epoch), else now.
fn source_ns(info: &MessageInfo) -> i64 {
    info.source_timestamp()
        .map(|t| t.to_nanos())
        .unwrap_or_else(now_ns)
}

fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// The recorder's own counts from its last line: received, written,
/// dropped, sequence gaps.
fn recorder_counts(log: &str) -> Option<[u64; 4]> {
    let line = log
        .lines()
        .rev()
        .find(|l| l.starts_with("bag record: stopped"))?;
    let after = |key: &str| -> Option<u64> {
        let i = line.find(key)? + key.len();
        line[i..]
            .split(|c: char| !c.is_ascii_digit())
            .next()?
            .parse()
            .ok()
    };
    Some([
        after("received ")?,
        after("written ")?,
        after("dropped ")?,
        after("sequence gaps ")?,
    ])
}

/// CPU of one process over the window (1.0 = one core).
#[derive(Debug, Clone)]
struct ProcCpu {
    name: String,
    total: f64,
    threads: Vec<(String, f64)>,
}

/// What the recorder did over the window.
#[derive(Debug, Clone)]
struct RecorderFigures {
    in_window: u64,
    per_s: f64,
    /// received, written, dropped, sequence gaps over the whole run.
    counts: Option<[u64; 4]>,
}

/// One run of one configuration.
#[derive(Debug, Clone)]
struct RunResult {
    config: Config,
    domain: u16,
    steps: i64,
    wall: f64,
    steps_per_s: f64,
    latency: Option<Percentiles>,
    step: Option<Percentiles>,
    unpaired: usize,
    recorder: Option<RecorderFigures>,
    cpu: Vec<ProcCpu>,
}

impl RunResult {
    fn cpu_of(&self, name: &str) -> Option<f64> {
        self.cpu.iter().find(|c| c.name == name).map(|c| c.total)
    }

    /// CPU of the three nodes together (one process or three).
    fn nodes_cpu(&self) -> Option<f64> {
        match self.config {
            Config::OneProcess => self.cpu_of("nodes"),
            Config::Separate => NODES.iter().map(|n| self.cpu_of(n)).sum(),
        }
    }

    fn to_json(&self) -> Value {
        let pct = |p: &Option<Percentiles>| {
            p.map(|p| json!({"p50_us": p.p50, "p99_us": p.p99, "max_us": p.max, "samples": p.n}))
        };
        json!({
            "config": self.config.key(),
            "domain_id": self.domain,
            "steps": self.steps,
            "wall_seconds": self.wall,
            "steps_per_s": self.steps_per_s,
            "state_to_command": pct(&self.latency),
            "control_step": pct(&self.step),
            "steps_without_command": self.unpaired,
            "recorder": self.recorder.as_ref().map(|r| json!({
                "messages_in_window": r.in_window,
                "messages_per_s": r.per_s,
                "received": r.counts.map(|c| c[0]),
                "written": r.counts.map(|c| c[1]),
                "dropped": r.counts.map(|c| c[2]),
                "sequence_gaps": r.counts.map(|c| c[3]),
            })),
            "cpu": self.cpu.iter().map(|c| json!({
                "process": c.name,
                "cores": c.total,
                "threads": c.threads.iter().map(|(n, f)| json!({"name": n, "cores": f})).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "nodes_cpu_cores": self.nodes_cpu(),
        })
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

/// One run: start the recorder and the nodes, measure, stop them.
async fn run_once(
    a: &BenchArgs,
    config: Config,
    domain: u16,
    bin_dir: &Path,
    log_dir: &Path,
) -> Result<RunResult, BoxError> {
    std::fs::create_dir_all(log_dir)
        .map_err(|e| format!("cannot create {}: {e}", log_dir.display()))?;
    let env = RosEnv {
        domain_id: domain,
        ..RosEnv::from_env()?
    };
    let (mut node, _) = NodeBuilder::new("loop_bench_observer")
        .args(RosArgs::default())
        .env(env)
        .without_logger()
        .build::<()>()?;
    // a deep reader history: the observer must not lose samples when it lags
    let deep = qos::default().history(History::KeepLast { depth: 4096 });
    let mut states = node.subscription::<msg::MultirotorState>(topics::STATE.name, deep.clone())?;
    let mut commands = node.subscription::<msg::MotorSpeeds>(topics::MOTOR_COMMAND.name, deep)?;

    let bag_path = log_dir.join("bag.mcap");
    let _ = std::fs::remove_file(&bag_path);
    let mut recorder = Vec::new();
    if !a.no_record {
        let args = vec![
            "record".to_string(),
            "-o".to_string(),
            bag_path.to_string_lossy().to_string(),
        ];
        recorder.push(spawn(&bin_dir.join("bag"), "bag", &args, domain, log_dir)?);
    }
    let mut nodes = Vec::new();
    let started = (|| -> Result<(), BoxError> {
        match config {
            Config::Separate => {
                for n in NODES {
                    nodes.push(spawn(
                        &bin_dir.join(n),
                        n,
                        &node_ros_args(n, a.frame),
                        domain,
                        log_dir,
                    )?);
                }
            }
            Config::OneProcess => {
                let args = vec![
                    "one-process".to_string(),
                    "--frame".to_string(),
                    a.frame.name().to_string(),
                    "--workers".to_string(),
                    a.workers.to_string(),
                ];
                nodes.push(spawn(
                    &std::env::current_exe()?,
                    "nodes",
                    &args,
                    domain,
                    log_dir,
                )?);
            }
        }
        Ok(())
    })();
    let measured = match started {
        Ok(()) => {
            measure(
                a,
                (config, domain),
                &mut states,
                &mut commands,
                &mut nodes,
                &recorder,
            )
            .await
        }
        Err(e) => Err(e),
    };
    stop(&mut nodes, Duration::from_secs(5)).await;
    stop(&mut recorder, Duration::from_secs(20)).await;
    node.shutdown().await;
    let (mut result, window_ns) = measured?;
    if let Some(r) = recorder.first() {
        let counts = recorder_counts(&std::fs::read_to_string(&r.log).unwrap_or_default());
        let bytes = std::fs::read(&bag_path)
            .map_err(|e| format!("cannot read the bag {}: {e}", bag_path.display()))?;
        let bag = multirotor_bag::reader::read_lenient(&bytes)?;
        let (from, to) = window_ns;
        let in_window = bag
            .messages
            .iter()
            .filter(|m| (from..=to).contains(&(m.log_time as i64)))
            .count() as u64;
        result.recorder = Some(RecorderFigures {
            in_window,
            per_s: in_window as f64 / ((to - from) as f64 / 1e9).max(1e-9),
            counts,
        });
        if !a.keep_bags {
            let _ = std::fs::remove_file(&bag_path);
        }
    }
    Ok(result)
}

/// Follow the loop until the window is done; the result (recorder figures
/// still to fill in) and the window in ns since the epoch.
async fn measure(
    a: &BenchArgs,
    (config, domain): (Config, u16),
    states: &mut multirotor_ros::Subscription<msg::MultirotorState>,
    commands: &mut multirotor_ros::Subscription<msg::MotorSpeeds>,
    nodes: &mut [Proc],
    recorder: &[Proc],
) -> Result<(RunResult, (i64, i64)), BoxError> {
    let steps = i64::try_from(a.steps.max(1))?;
    let warmup = i64::try_from(a.warmup)?;
    let mut pids: Vec<(String, u32)> = nodes
        .iter()
        .chain(recorder)
        .map(|p| (p.name.clone(), p.child.id()))
        .collect();
    pids.push(("observer".to_string(), std::process::id()));

    let mut k0: Option<i64> = None;
    let mut window: Option<Window> = None;
    let mut state_src: HashMap<i64, i64> = HashMap::new();
    let mut command_src: HashMap<i64, i64> = HashMap::new();
    let mut check = tokio::time::interval(Duration::from_millis(100));
    let mut last_progress = Instant::now();
    let started = Instant::now();
    let end = loop {
        tokio::select! {
            Some((m, info)) = states.recv_with_info() => {
                last_progress = Instant::now();
                let k = step_index(&m.header.stamp);
                let Some(k0) = k0 else { continue };
                if k < k0 {
                    continue;
                }
                state_src.entry(k).or_insert_with(|| source_ns(&info));
                if window.is_none() {
                    window = Some(Window {
                        k_start: k,
                        at: Instant::now(),
                        at_ns: now_ns(),
                        cpu: sample_all(&pids),
                    });
                }
                if k >= k0 + steps {
                    break (k, Instant::now(), now_ns(), sample_all(&pids));
                }
            }
            Some((m, info)) = commands.recv_with_info() => {
                let k = step_index(&m.header.stamp);
                k0.get_or_insert(k + warmup);
                command_src.entry(k).or_insert_with(|| source_ns(&info));
            }
            _ = check.tick() => {
                for p in nodes.iter_mut() {
                    if let Ok(Some(status)) = p.child.try_wait() {
                        return Err(format!("{} exited early ({status}); its log:\n{}", p.name, tail(&p.log, 20)).into());
                    }
                }
                let limit = if k0.is_some() { 10 } else { 30 };
                if last_progress.elapsed() > Duration::from_secs(limit) || (k0.is_none() && started.elapsed() > Duration::from_secs(limit)) {
                    return Err(format!(
                        "no progress for {limit} s ({}); logs: {}",
                        if k0.is_none() { "no motor_command yet" } else { "no state" },
                        nodes.first().map(|p| p.log.display().to_string()).unwrap_or_default()
                    ).into());
                }
            }
        }
    };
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
    for k in w.k_start..k_end {
        let Some(s) = state_src.get(&k) else { continue };
        match command_src.get(&k) {
            Some(c) => latencies.push(c - s),
            None => unpaired += 1,
        }
        if let Some(next) = state_src.get(&(k + 1)) {
            periods.push(next - s);
        }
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
        },
        (w.at_ns, end_ns),
    ))
}

/// Best run (most steps/s) of a configuration and the spread of a figure.
struct Summary<'a> {
    runs: Vec<&'a RunResult>,
}

impl<'a> Summary<'a> {
    fn best(&self) -> Option<&'a RunResult> {
        self.runs
            .iter()
            .copied()
            .max_by(|a, b| a.steps_per_s.total_cmp(&b.steps_per_s))
    }
    fn spread(&self, f: &dyn Fn(&RunResult) -> Option<f64>) -> Option<(f64, f64)> {
        let v: Vec<f64> = self.runs.iter().filter_map(|r| f(r)).collect();
        if v.is_empty() {
            return None;
        }
        Some((
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ))
    }
}

type Figure = (
    &'static str,
    Box<dyn Fn(&RunResult) -> Option<f64>>,
    &'static str,
);

fn figures() -> Vec<Figure> {
    let pct = |name,
               f: fn(&RunResult) -> Option<Percentiles>,
               g: fn(Percentiles) -> f64|
     -> Figure { (name, Box::new(move |r: &RunResult| f(r).map(g)), "us") };
    let cpu = |name: &'static str, process: &'static str| -> Figure {
        (
            name,
            Box::new(move |r: &RunResult| r.cpu_of(process)),
            "cores",
        )
    };
    vec![
        (
            "control steps/s",
            Box::new(|r: &RunResult| Some(r.steps_per_s)),
            "n",
        ),
        pct("state→command p50 (µs)", |r| r.latency, |p| p.p50),
        pct("state→command p99 (µs)", |r| r.latency, |p| p.p99),
        pct("state→command max (µs)", |r| r.latency, |p| p.max),
        pct("control step p50 (µs)", |r| r.step, |p| p.p50),
        pct("control step p99 (µs)", |r| r.step, |p| p.p99),
        pct("control step max (µs)", |r| r.step, |p| p.max),
        (
            "recorder messages/s",
            Box::new(|r: &RunResult| r.recorder.as_ref().map(|x| x.per_s)),
            "n",
        ),
        cpu("CPU plant_node (cores)", "plant_node"),
        cpu("CPU allocator_node (cores)", "allocator_node"),
        cpu("CPU stabilizer_node (cores)", "stabilizer_node"),
        (
            "CPU three nodes (cores)",
            Box::new(|r: &RunResult| r.nodes_cpu()),
            "cores",
        ),
        cpu("CPU bag record (cores)", "bag"),
        cpu("CPU observer (cores)", "observer"),
    ]
}

fn fmt(x: f64, unit: &str) -> String {
    match unit {
        "cores" => format!("{x:.2}"),
        "us" => format!("{x:.0}"),
        _ => format!("{x:.0}"),
    }
}

/// The table: best run of each configuration, [min–max] over the runs, and
/// the ratio one process / three processes of the best runs.
fn table(a: &BenchArgs, results: &[RunResult]) -> String {
    let by = |c: Config| Summary {
        runs: results.iter().filter(|r| r.config == c).collect(),
    };
    let (sep, one) = (by(Config::Separate), by(Config::OneProcess));
    let cell = |s: &Summary, f: &dyn Fn(&RunResult) -> Option<f64>, unit: &str| -> String {
        match (s.best().and_then(f), s.spread(f)) {
            (Some(v), Some((lo, hi))) if s.runs.len() > 1 => {
                format!("{} [{}–{}]", fmt(v, unit), fmt(lo, unit), fmt(hi, unit))
            }
            (Some(v), _) => fmt(v, unit),
            _ => "–".to_string(),
        }
    };
    let mut out = format!(
        "loop_bench: {} lockstep, {} control steps measured after {} warm-up steps, recorder {}, \
         {} run(s) per configuration (best run by steps/s, [min–max] over runs)\n",
        a.frame.name(),
        a.steps,
        a.warmup,
        if a.no_record { "off" } else { "on" },
        a.repeat
    );
    out += &format!(
        "{:30} | {:>24} | {:>24} | {:>9}\n",
        "", "(a) three processes", "(b) one process", "(b)/(a)"
    );
    out += &format!("{}\n", "-".repeat(30 + 3 + 24 + 3 + 24 + 3 + 9));
    for (name, f, unit) in figures() {
        let (a_best, b_best) = (sep.best().and_then(&f), one.best().and_then(&f));
        if a_best.is_none() && b_best.is_none() {
            continue;
        }
        let ratio = match (a_best, b_best) {
            (Some(x), Some(y)) if x != 0.0 => format!("{:.2}", y / x),
            _ => "–".to_string(),
        };
        out += &format!(
            "{:30} | {:>24} | {:>24} | {:>9}\n",
            name,
            cell(&sep, &f, unit),
            cell(&one, &f, unit),
            ratio
        );
    }
    for (label, s) in [("(a)", &sep), ("(b)", &one)] {
        if let Some(b) = s.best() {
            if let Some(r) = &b.recorder {
                if let Some([rec, wr, dr, gaps]) = r.counts {
                    out += &format!(
                        "{label} recorder over the whole run: received {rec}, written {wr}, dropped {dr}, sequence gaps {gaps}\n"
                    );
                }
            }
            if b.unpaired > 0 {
                out += &format!(
                    "{label} {} steps without a motor_command seen\n",
                    b.unpaired
                );
            }
            if b.config == Config::OneProcess {
                if let Some(c) = b.cpu.iter().find(|c| c.name == "nodes") {
                    let threads: Vec<String> = c
                        .threads
                        .iter()
                        .filter(|(_, f)| *f >= 0.005)
                        .map(|(n, f)| format!("{n} {f:.2}"))
                        .collect();
                    out += &format!(
                        "(b) threads of the one process (cores): {}\n",
                        threads.join(", ")
                    );
                }
            }
        }
    }
    for (label, s) in [("(a) three processes", &sep), ("(b) one process", &one)] {
        if let Some(b) = s.best() {
            let p99 = b.latency.map(|p| p.p99);
            out += &format!(
                "{label}: {:.0} steps/s ({} ≥ {TARGET_STEPS_PER_S:.0}), state→command p99 {} µs ({} ≤ {TARGET_P99_US:.0})\n",
                b.steps_per_s,
                if b.steps_per_s >= TARGET_STEPS_PER_S { "meets" } else { "MISSES" },
                p99.map(|p| format!("{p:.0}")).unwrap_or("–".into()),
                if p99.is_some_and(|p| p <= TARGET_P99_US) { "meets" } else { "MISSES" },
            );
        }
    }
    out
}

fn to_json(a: &BenchArgs, results: &[RunResult]) -> Value {
    let best = |c: Config| {
        results
            .iter()
            .filter(|r| r.config == c)
            .max_by(|x, y| x.steps_per_s.total_cmp(&y.steps_per_s))
    };
    let ratio = match (best(Config::Separate), best(Config::OneProcess)) {
        (Some(x), Some(y)) => {
            let mut m = serde_json::Map::new();
            for (name, f, _) in figures() {
                if let (Some(p), Some(q)) = (f(x), f(y)) {
                    if p != 0.0 {
                        m.insert(name.to_string(), json!(q / p));
                    }
                }
            }
            Some(Value::Object(m))
        }
        _ => None,
    };
    json!({
        "frame": a.frame.name(),
        "steps": a.steps,
        "warmup": a.warmup,
        "repeat": a.repeat,
        "recorder": !a.no_record,
        "workers_one_process": a.workers,
        "targets": {"steps_per_s": TARGET_STEPS_PER_S, "state_to_command_p99_us": TARGET_P99_US},
        "runs": results.iter().map(RunResult::to_json).collect::<Vec<_>>(),
        "best": {
            "separate": best(Config::Separate).map(RunResult::to_json),
            "one_process": best(Config::OneProcess).map(RunResult::to_json),
        },
        "ratio_one_process_over_separate": ratio,
    })
}

async fn bench(a: BenchArgs) -> Result<(), BoxError> {
    if a.repeat == 0 || a.repeat > 50 {
        return Err("--repeat must be 1..=50".into());
    }
    if a.steps == 0 || a.steps > 10_000_000 {
        return Err("--steps must be 1..=10000000".into());
    }
    if a.workers == 0 || a.workers > 64 {
        return Err("--workers must be 1..=64".into());
    }
    let exe = std::env::current_exe()?;
    let bin_dir = exe
        .parent()
        .ok_or("cannot find the folder of this executable")?
        .to_path_buf();
    let mut needed: Vec<&str> = NODES.to_vec();
    if !a.no_record {
        needed.push("bag");
    }
    for b in needed {
        if !bin_dir.join(b).is_file() {
            return Err(format!(
                "{} is missing: build it first (cargo build --release -p plant_node -p allocator_node \
                 -p stabilizer_node -p multirotor_bag -p loop_bench, or scripts/bench_loop.sh)",
                bin_dir.join(b).display()
            )
            .into());
        }
    }
    let log_root = match &a.log_dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("loop_bench-{}", std::process::id())),
    };
    let configs: Vec<Config> = match a.only {
        Some(c) => vec![c],
        None => vec![Config::Separate, Config::OneProcess],
    };
    let total = configs.len() * a.repeat;
    if usize::from(a.domain_base) + total > 232 {
        return Err("--domain-base + runs must stay within ROS_DOMAIN_ID 232".into());
    }
    let mut results = Vec::new();
    for i in 0..total {
        let config = configs[i % configs.len()];
        let domain = a.domain_base + i as u16;
        let dir = log_root.join(format!("run{}_{}", i + 1, config.key()));
        eprintln!(
            "loop_bench: run {}/{total}: {} (ROS_DOMAIN_ID {domain}, logs in {})",
            i + 1,
            config.label(),
            dir.display()
        );
        let r = run_once(&a, config, domain, &bin_dir, &dir).await?;
        eprintln!(
            "loop_bench:   {} steps in {:.2} s: {:.0} steps/s, state→command p50 {} µs, p99 {} µs",
            r.steps,
            r.wall,
            r.steps_per_s,
            r.latency
                .map(|p| format!("{:.0}", p.p50))
                .unwrap_or("–".into()),
            r.latency
                .map(|p| format!("{:.0}", p.p99))
                .unwrap_or("–".into()),
        );
        results.push(r);
    }
    let t = table(&a, &results);
    if a.json {
        eprint!("{t}");
        println!("{}", to_json(&a, &results));
    } else {
        print!("{t}");
    }
    Ok(())
}

/// The three nodes as tasks of one tokio runtime, until SIGINT/SIGTERM.
fn one_process(frame: FrameKind, workers: usize) -> ExitCode {
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers.max(1))
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("loop_bench one-process: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let ros = |node: &str| {
        let mut v = vec![node.to_string()];
        v.extend(node_ros_args(node, frame));
        RosArgs::split(v).map(|(_, r)| r)
    };
    let (p, al, st) = match (ros(NODES[0]), ros(NODES[1]), ros(NODES[2])) {
        (Ok(p), Ok(a), Ok(s)) => (p, a, s),
        _ => {
            eprintln!("loop_bench one-process: bad ROS arguments");
            return ExitCode::FAILURE;
        }
    };
    let outcomes = rt.block_on(async move {
        let plant = tokio::spawn(plant_node::node::run(p));
        let allocator = tokio::spawn(allocator_node::node::run(al));
        let stabilizer = tokio::spawn(stabilizer_node::node::run(st));
        let (x, y, z) = tokio::join!(plant, allocator, stabilizer);
        [x, y, z].map(|r| match r {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(e.to_string()),
            Err(e) => Err(format!("task: {e}")),
        })
    });
    let mut code = ExitCode::SUCCESS;
    for (name, o) in NODES.iter().zip(outcomes) {
        if let Err(e) = o {
            eprintln!("loop_bench one-process: {name}: {e}");
            code = ExitCode::FAILURE;
        }
    }
    code
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if std::env::var("MULTIROTOR_NETNS").as_deref() != Ok("1") {
        eprintln!(
            "loop_bench: refusing to open DDS outside scripts/netns (discovery would reach the real network); \
             run scripts/bench_loop.sh or scripts/netns target/release/loop_bench"
        );
        return ExitCode::from(2);
    }
    match cli.command {
        Some(Sub::OneProcess { frame, workers }) => one_process(frame, workers),
        None => {
            let rt = match tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
            {
                Ok(rt) => rt,
                Err(e) => {
                    eprintln!("loop_bench: cannot start the async runtime: {e}");
                    return ExitCode::FAILURE;
                }
            };
            match rt.block_on(bench(cli.bench)) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("loop_bench: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorder_line() {
        let log = "bag record: writing x.mcap\n\
                   bag record: stopped (Interrupt); received 61234, written 61230, dropped 4, sequence gaps 0, \
                   sent before we matched 2, duplicates ignored 1; 11 topics in x.mcap\n  /state 20000 [..]\n";
        assert_eq!(recorder_counts(log), Some([61234, 61230, 4, 0]));
        assert_eq!(recorder_counts("bag record: writing x.mcap\n"), None);
    }

    #[test]
    fn step_indices() {
        assert_eq!(step_index(&Time::from_nanos(0)), 0);
        assert_eq!(step_index(&Time::from_nanos(1_000_000)), 1);
        assert_eq!(step_index(&Time::from_nanos(2_999_999)), 3);
        assert_eq!(step_index(&Time::from_nanos(12_000_000_000)), 12_000);
    }

    #[test]
    fn the_same_parameters_in_both_configurations() {
        let p = node_ros_args("plant_node", FrameKind::Quad);
        assert!(p.contains(&"mode:=lockstep".to_string()));
        assert!(p.contains(&"frame:=quad".to_string()));
        let (_, ros) = RosArgs::split(std::iter::once("x".to_string()).chain(p)).unwrap();
        assert_eq!(ros.params.len(), 3);
    }
}
