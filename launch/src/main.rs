//! `multirotor_launch`: the default scenario end to end over DDS.
//!
//! Starts `plant_node`, `allocator_node` and `stabilizer_node` (the binaries
//! next to this one), waits until the stabilizer has a law for the hover
//! allocation, flies the hexa in hover, publishes `fault_set` (motor 1) at
//! 0.5 s of simulated time, runs to 3 s, stops the nodes with SIGINT and
//! prints a summary: fault type, largest tilt, altitude error, and whether
//! the vehicle held (largest tilt after the fault < 0.05 rad and altitude
//! error < 0.2 m).
//!
//! Must run inside `scripts/netns` (DDS discovery multicasts on every
//! interface), e.g. `scripts/main_job.sh`, which builds and runs it there.
//!
//! **Lockstep** (default): the plant advances one control period per
//! command. So that the fault strikes at the same step on every run, the
//! launcher relays the plant's `state` to the stabilizer (which listens on
//! `state_gated`): at the first state with t ≥ fail-at it holds that
//! state back, publishes the fault set, waits until the plant has stopped
//! the motors (it republishes the state), the allocator has published the
//! new allocation and the stabilizer its new law, and only then passes the
//! state on. Two runs give the same final state to the last bit.
//!
//! **Realtime** (`--realtime`): the plant is paced by the wall clock and
//! the stabilizer listens to `state` directly. Times are counted from the
//! first state after the stabilizer is ready (the plant hovers open loop on
//! its hover allocation until then).

use std::{
    fs::File,
    path::{Path, PathBuf},
    process::{Child, Command, ExitCode, Stdio},
    time::{Duration, Instant},
};

use clap::Parser;
use multirotor_model::{FaultSet, FrameKind};
use multirotor_msgs::msg;
use multirotor_ros::{convert, qos, topics, BoxError, NodeBuilder, RosArgs, Shutdown};
use serde_json::json;

/// The topic the stabilizer reads states from in lockstep.
const GATED_STATE: &str = "state_gated";
/// What "held" means: largest tilt after the fault (rad) and altitude error (m).
const TILT_LIMIT: f64 = 0.05;
const ALTITUDE_LIMIT: f64 = 0.2;

#[derive(Parser, Debug)]
#[command(
    name = "multirotor_launch",
    version,
    about = "Fly the motor-failure scenario over DDS with the three nodes and print a summary (run inside scripts/netns)"
)]
struct Args {
    /// quad, hexa or octo.
    #[arg(long, default_value = "hexa")]
    frame: FrameKind,
    /// Motors that fail, 1-based, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    failed: Vec<u32>,
    /// Simulated time at which they fail (s).
    #[arg(long, default_value_t = 0.5)]
    fail_at: f64,
    /// Simulated time to fly (s).
    #[arg(long, default_value_t = 3.0)]
    duration: f64,
    /// Pace the plant to the wall clock.
    #[arg(long, conflicts_with = "lockstep")]
    realtime: bool,
    /// One control period per command, reproducible (the default).
    #[arg(long)]
    lockstep: bool,
    /// ROS_DOMAIN_ID for the launcher and the nodes (default: the environment's, else 0).
    #[arg(long)]
    domain_id: Option<u16>,
    /// Stabilizer off: the feed-forward alone (chapter 5).
    #[arg(long)]
    passive: bool,
    /// The thesis's model on every node: no rotor or body drag, instantaneous
    /// motors (default: the physical model, docs/physics.md).
    #[arg(long)]
    no_drag: bool,
    /// Record every topic into this MCAP bag with `bag record` (if that binary is built).
    #[arg(long, value_name = "PATH")]
    record: Option<PathBuf>,
    /// Where the nodes' logs go (default: a new folder under the temp dir).
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
}

struct Node {
    name: &'static str,
    child: Child,
    log: PathBuf,
}

fn spawn(
    bin_dir: &Path,
    name: &'static str,
    args: &[String],
    log_dir: &Path,
) -> Result<Node, BoxError> {
    let exe = bin_dir.join(name);
    let log = log_dir.join(format!("{name}.log"));
    let out = File::create(&log).map_err(|e| format!("cannot create {}: {e}", log.display()))?;
    let err = out.try_clone()?;
    let child = Command::new(&exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    Ok(Node { name, child, log })
}

fn interrupt(node: &Node) {
    if let Ok(pid) = i32::try_from(node.child.id()) {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid),
            nix::sys::signal::Signal::SIGINT,
        );
    }
}

/// SIGINT, then up to 5 s, then SIGKILL. Returns a line per node.
async fn stop(nodes: &mut [Node]) -> Vec<String> {
    for n in nodes.iter() {
        interrupt(n);
    }
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut lines = Vec::new();
    for n in nodes.iter_mut() {
        loop {
            match n.child.try_wait() {
                Ok(Some(status)) => {
                    lines.push(format!("{}: {status}", n.name));
                    break;
                }
                Ok(None) if Instant::now() < deadline => {
                    tokio::time::sleep(Duration::from_millis(20)).await
                }
                _ => {
                    let _ = n.child.kill();
                    let _ = n.child.wait();
                    lines.push(format!("{}: killed after 5 s", n.name));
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

/// What the run saw.
#[derive(Default)]
struct Track {
    t0: Option<f64>,
    states: usize,
    r3_0: f64,
    max_tilt_before: f64,
    max_tilt_after: f64,
    max_alt_err: f64,
    last: Option<msg::MultirotorState>,
}

impl Track {
    fn observe(&mut self, m: &msg::MultirotorState, failed: bool) {
        let t = m.header.stamp.as_secs_f64();
        let t0 = *self.t0.get_or_insert_with(|| {
            self.r3_0 = m.position.z;
            t
        });
        if t < t0 {
            return;
        }
        self.states += 1;
        let tilt = m.theta.abs().max(m.phi.abs());
        if failed {
            self.max_tilt_after = self.max_tilt_after.max(tilt);
        } else {
            self.max_tilt_before = self.max_tilt_before.max(tilt);
        }
        self.max_alt_err = self.max_alt_err.max((m.position.z - self.r3_0).abs());
        self.last = Some(m.clone());
    }
}

/// Waiting, in lockstep, for the fault to have reached every node.
struct Gate {
    held: msg::MultirotorState,
    plant: bool,
    allocator: bool,
    stabilizer: bool,
    deadline: Instant,
}

async fn run(args: Args) -> Result<bool, BoxError> {
    let lockstep = !args.realtime;
    let faults = FaultSet::from_list(args.frame, &args.failed)?;
    if !(args.fail_at.is_finite() && args.duration.is_finite() && args.duration > 0.0) {
        return Err("--fail-at and --duration must be finite, --duration positive".into());
    }
    let exe = std::env::current_exe()?;
    let bin_dir = exe
        .parent()
        .ok_or("cannot find the folder of this executable")?
        .to_path_buf();
    for b in ["plant_node", "allocator_node", "stabilizer_node"] {
        if !bin_dir.join(b).is_file() {
            return Err(format!(
                "{} is missing: build the nodes first (cargo build --release -p plant_node -p allocator_node \
                 -p stabilizer_node -p multirotor_launch, or scripts/main_job.sh)",
                bin_dir.join(b).display()
            )
            .into());
        }
    }
    let log_dir = match &args.log_dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("multirotor_launch-{}", std::process::id())),
    };
    std::fs::create_dir_all(&log_dir)
        .map_err(|e| format!("cannot create {}: {e}", log_dir.display()))?;

    let mut shutdown = Shutdown::new()?;
    let (mut node, _) = NodeBuilder::new("multirotor_launch")
        .args(RosArgs::default())
        .build::<()>()?;
    let fault_pub = node.advertise(topics::FAULT_SET)?;
    let gated = node.publisher::<msg::MultirotorState>(GATED_STATE, qos::default())?;
    let mut states = node.subscribe(topics::STATE)?;
    let mut allocations = node.subscribe(topics::ALLOCATION)?;
    let mut statuses = node.subscribe(topics::STABILIZER_STATUS)?;

    let frame = format!("frame:={}", args.frame.name());
    let drag = if args.no_drag {
        "drag:=false"
    } else {
        "drag:=true"
    };
    let motor_lag = if args.no_drag {
        "motor_time_constant:=0.0".to_string()
    } else {
        format!(
            "motor_time_constant:={}",
            multirotor_model::frame::PHYSICAL_MOTOR_TIME_CONSTANT
        )
    };
    let mode = format!("mode:={}", if lockstep { "lockstep" } else { "realtime" });
    let p = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let mut nodes = Vec::new();
    let started = (|| -> Result<(), BoxError> {
        nodes.push(spawn(
            &bin_dir,
            "plant_node",
            &p(&[
                "--ros-args",
                "-p",
                &frame,
                "-p",
                &mode,
                "-p",
                "lockstep_timeout:=0.2",
                "-p",
                drag,
                "-p",
                &motor_lag,
            ]),
            &log_dir,
        )?);
        nodes.push(spawn(
            &bin_dir,
            "allocator_node",
            &p(&["--ros-args", "-p", &frame, "-p", drag]),
            &log_dir,
        )?);
        let mut stab = p(&[
            "--ros-args",
            "-p",
            drag,
            "-p",
            if args.passive {
                "active:=false"
            } else {
                "active:=true"
            },
        ]);
        if lockstep {
            stab.extend(p(&["-r", &format!("state:={GATED_STATE}")]));
        }
        nodes.push(spawn(&bin_dir, "stabilizer_node", &stab, &log_dir)?);
        if let Some(path) = &args.record {
            let bag = bin_dir.join("bag");
            if bag.is_file() {
                let path = path.to_string_lossy().to_string();
                nodes.push(spawn(
                    &bin_dir,
                    "bag",
                    &p(&["record", "-o", &path]),
                    &log_dir,
                )?);
            } else {
                log::warn!("{} is not built: not recording", bag.display());
            }
        }
        Ok(())
    })();
    if let Err(e) = started {
        stop(&mut nodes).await;
        return Err(e);
    }

    let wall = Instant::now();
    let mut track = Track::default();
    let mut fault_type: Option<msg::Allocation> = None;
    let mut last_status: Option<msg::StabilizerStatus> = None;
    let mut ready = false;
    let mut failed = false;
    let mut gate: Option<Gate> = None;
    let mut outcome: Result<(), String> = Ok(());
    let mut check = tokio::time::interval(Duration::from_millis(100));
    let mut last_state_at = Instant::now();
    let mut recorder_gone = false;
    let requested = faults.failed_motors();
    let remaining = faults.remaining_motors().len() as u32;

    'run: loop {
        // release a held state once the fault has reached every node
        if let Some(g) = &gate {
            let timed_out = Instant::now() > g.deadline;
            if (g.plant && g.allocator && g.stabilizer) || timed_out {
                if timed_out {
                    log::warn!(
                        "the fault did not reach every node within 10 s (plant {}, allocator {}, stabilizer {}); going on",
                        g.plant, g.allocator, g.stabilizer
                    );
                }
                let held = g.held.clone();
                gate = None;
                gated.publish(held)?;
            }
        }
        tokio::select! {
            signal = shutdown.recv() => {
                outcome = Err(format!("{signal:?}: stopped early"));
                break 'run;
            }
            _ = check.tick() => {
                for n in nodes.iter_mut() {
                    if let Ok(Some(status)) = n.child.try_wait() {
                        if n.name == "bag" {
                            if !recorder_gone {
                                recorder_gone = true;
                                log::warn!("bag record exited ({status}); flying on without recording:\n{}", tail(&n.log, 10));
                            }
                            continue;
                        }
                        outcome = Err(format!("{} exited early ({status}); its log:\n{}", n.name, tail(&n.log, 20)));
                        break 'run;
                    }
                }
                let since = last_state_at.elapsed();
                if since > Duration::from_secs(if ready { 10 } else { 30 }) {
                    outcome = Err(format!(
                        "no progress for {:.0} s ({}); logs in {}",
                        since.as_secs_f64(),
                        if ready { "no state" } else { "the stabilizer has no law yet" },
                        log_dir.display()
                    ));
                    break 'run;
                }
            }
            Some(a) = allocations.recv() => {
                if let Some(g) = gate.as_mut() {
                    if a.failed_motors == requested {
                        g.allocator = true;
                    }
                }
                fault_type = Some(a);
            }
            Some(s) = statuses.recv() => {
                if !ready && s.controllable {
                    ready = true;
                    last_state_at = Instant::now();
                    log::info!("stabilizer ready: {}", s.message);
                }
                if let Some(g) = gate.as_mut() {
                    if g.allocator && (s.gain_rows == remaining || !s.controllable) {
                        g.stabilizer = true;
                    }
                }
                last_status = Some(s);
            }
            Some(m) = states.recv() => {
                if !ready {
                    continue;
                }
                last_state_at = Instant::now();
                let t = m.header.stamp.as_secs_f64();
                let t0 = track.t0.unwrap_or(t);
                if let Some(g) = gate.as_mut() {
                    let stopped = requested.iter().all(|&j| {
                        m.rpm.get(usize::from(j) - 1).is_some_and(|w| *w == 0.0)
                    });
                    if m.header.stamp == g.held.header.stamp && stopped {
                        g.plant = true;
                        g.held = m;
                    }
                    continue;
                }
                track.observe(&m, failed);
                if t - t0 >= args.duration - 1e-9 {
                    break 'run;
                }
                if !failed && t - t0 >= args.fail_at - 1e-9 {
                    failed = true;
                    fault_pub.publish(convert::fault_set_msg(&faults))?;
                    log::info!("t = {:.4} s: failing motors {}", t - t0, faults.label());
                    if lockstep {
                        gate = Some(Gate {
                            held: m,
                            plant: false,
                            allocator: false,
                            stabilizer: false,
                            deadline: Instant::now() + Duration::from_secs(10),
                        });
                        continue;
                    }
                }
                if lockstep {
                    gated.publish(m)?;
                }
            }
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let stopped = stop(&mut nodes).await;
    node.shutdown().await;

    let last = track.last.clone().unwrap_or_default();
    let t0 = track.t0.unwrap_or(0.0);
    let ft = fault_type
        .as_ref()
        .map(|a| convert::fault_type_label(a.fault_type))
        .unwrap_or("unknown");
    let held =
        outcome.is_ok() && track.max_tilt_after < TILT_LIMIT && track.max_alt_err < ALTITUDE_LIMIT;
    if args.json {
        let summary = json!({
            "frame": args.frame.name(),
            "failed_motors": requested,
            "fail_at": args.fail_at,
            "duration": args.duration,
            "mode": if lockstep { "lockstep" } else { "realtime" },
            "active": !args.passive,
            "fault_type": ft,
            "allocation_rpm": fault_type.as_ref().map(|a| a.rpm.clone()),
            "max_tilt_before_fault": track.max_tilt_before,
            "max_tilt_after_fault": track.max_tilt_after,
            "max_altitude_error": track.max_alt_err,
            "held": held,
            "states": track.states,
            "wall_seconds": wall_s,
            "final": {
                "t": last.header.stamp.as_secs_f64() - t0,
                "psi": last.psi, "theta": last.theta, "phi": last.phi,
                "psi_dot": last.psi_dot, "theta_dot": last.theta_dot, "phi_dot": last.phi_dot,
                "position": [last.position.x, last.position.y, last.position.z],
                "velocity": [last.velocity.x, last.velocity.y, last.velocity.z],
                "rpm": last.rpm,
            },
            "stabilizer": last_status.as_ref().map(|s| s.message.clone()),
            "error": outcome.as_ref().err(),
            "logs": log_dir.display().to_string(),
        });
        println!("{summary}");
    } else {
        let fmt_rpm = |v: &[f64]| {
            v.iter()
                .map(|w| format!("{w:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "multirotor_launch: {}, motors {} fail at t = {} s, stabilizer {}, {}, {} s simulated ({} states in {:.1} s wall)",
            args.frame.name(),
            faults.label(),
            args.fail_at,
            if args.passive { "off" } else { "on" },
            if lockstep { "lockstep" } else { "realtime" },
            args.duration,
            track.states,
            wall_s
        );
        println!(
            "  fault type      {ft}{}",
            fault_type
                .as_ref()
                .map(|a| format!(
                    " (feed-forward rpm [{}], ψ̈ = {:.4} rad/s²)",
                    fmt_rpm(&a.rpm),
                    a.psi_ddot
                ))
                .unwrap_or_default()
        );
        println!(
            "  largest tilt    {:.3e} rad ({:.3}°) after the fault, {:.3e} rad before",
            track.max_tilt_after,
            track.max_tilt_after.to_degrees(),
            track.max_tilt_before
        );
        println!(
            "  altitude error  {:.3e} m (largest |r3 − {:.3} m|)",
            track.max_alt_err, track.r3_0
        );
        println!(
            "  final           t = {:.3} s, r = ({:.4}, {:.4}, {:.4}) m, ψ θ φ = ({:.5}, {:.5}, {:.5}) rad, rpm [{}]",
            last.header.stamp.as_secs_f64() - t0,
            last.position.x,
            last.position.y,
            last.position.z,
            last.psi,
            last.theta,
            last.phi,
            fmt_rpm(&last.rpm)
        );
        if let Some(s) = &last_status {
            println!("  stabilizer      {}", s.message);
        }
        println!(
            "  held            {} (tilt after the fault < {TILT_LIMIT} rad, altitude error < {ALTITUDE_LIMIT} m)",
            if held { "yes" } else { "NO" }
        );
        println!("  nodes           {}", stopped.join("; "));
        println!("  logs            {}", log_dir.display());
    }
    if let Err(e) = outcome {
        eprintln!("multirotor_launch: {e}");
        return Err(e.into());
    }
    Ok(held)
}

fn main() -> ExitCode {
    let args = Args::parse();
    if std::env::var("MULTIROTOR_NETNS").as_deref() != Ok("1") {
        eprintln!(
            "multirotor_launch: refusing to open DDS outside scripts/netns (discovery would reach the real network); \
             run scripts/main_job.sh or scripts/netns cargo run --release -p multirotor_launch"
        );
        return ExitCode::from(2);
    }
    if let Some(d) = args.domain_id {
        // before any thread exists: the children inherit it
        std::env::set_var("ROS_DOMAIN_ID", d.to_string());
    }
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("multirotor_launch: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match rt.block_on(run(args)) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(3),
        Err(e) => {
            eprintln!("multirotor_launch: {e}");
            ExitCode::FAILURE
        }
    }
}
