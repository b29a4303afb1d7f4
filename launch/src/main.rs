//! `multirotor_launch`: the default scenario end to end over DDS.
//!
//! Starts `plant_node`, `allocator_node` and `stabilizer_node` (the binaries
//! next to this one), waits until the stabilizer has a law for the hover
//! allocation, flies the hexa in hover, publishes `fault_set` (motor 1) at
//! 0.5 s of simulated time, runs to 3 s, stops the nodes with SIGINT and
//! prints a summary: fault type, largest tilt, altitude error, and whether
//! the vehicle held (largest tilt after the fault < 0.05 rad and altitude
//! error < 0.2 m). With `--detect` (`state` is then the plant's noisy
//! estimate) these are judged on the exact `state_truth`, the tilt limit
//! 0.1 rad; the estimate's figures are reported beside them.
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

mod flight;
mod keystore;
mod message_yaml;
mod operator;
mod summary;

use std::{
    path::PathBuf,
    process::ExitCode,
    time::{Duration, Instant},
};

use clap::Parser;
use multirotor_model::{FaultSet, FrameKind};
use multirotor_procs::{
    nodes::{NodeConfig, DETECTOR, NODES},
    Child,
};
use multirotor_ros::{BoxError, NodeBuilder, RosArgs, Shutdown};

use flight::{Flight, Topics, GATED_STATE};

#[derive(Parser, Debug)]
#[command(
    name = "multirotor_launch",
    version,
    about = "Fly the motor-failure scenario over DDS with the three nodes and print a summary (run inside scripts/netns)"
)]
pub struct Args {
    /// quad, hexa or octo.
    #[arg(long, default_value = "hexa")]
    pub frame: FrameKind,
    /// A vehicle file (docs/vehicle.md) every node flies instead of --frame
    /// (its own motor lag stands); not with --frame.
    #[arg(long, value_name = "FILE", conflicts_with = "frame")]
    pub vehicle: Option<String>,
    /// Motors that fail, 1-based, comma separated (default 1; none when
    /// --degraded or --stuck is given without it).
    #[arg(long, value_delimiter = ',')]
    pub failed: Option<Vec<u32>>,
    /// Motors that lose effectiveness at --fail-at, MOTOR:EFFECTIVENESS,…
    /// e.g. 3:0.6 (docs/partial_faults.md); published on `fault_set` with the failed ones.
    #[arg(long, value_name = "M:ETA,...")]
    pub degraded: Option<String>,
    /// Motors stuck at a speed from --fail-at, MOTOR:RPM,…, e.g. 2:5130.
    #[arg(long, value_name = "M:RPM,...")]
    pub stuck: Option<String>,
    /// Simulated time at which they fail (s).
    #[arg(long, default_value_t = 0.5)]
    pub fail_at: f64,
    /// Simulated time to fly (s).
    #[arg(long, default_value_t = 3.0)]
    pub duration: f64,
    /// Pace the plant to the wall clock.
    #[arg(long, conflicts_with = "lockstep")]
    pub realtime: bool,
    /// One control period per command, reproducible (the default).
    #[arg(long)]
    pub lockstep: bool,
    /// ROS_DOMAIN_ID for the launcher and the nodes (default: the environment's, else 0).
    #[arg(long)]
    pub domain_id: Option<u16>,
    /// Stabilizer off: the feed-forward alone (chapter 5).
    #[arg(long)]
    pub passive: bool,
    /// The thesis's model on every node: no rotor or body drag, instantaneous
    /// motors (default: the physical model, docs/physics.md).
    #[arg(long)]
    pub no_drag: bool,
    /// Attitude and altitude only: the stabilizer does not hold the position
    /// (docs/position.md).
    #[arg(long)]
    pub no_position_hold: bool,
    /// The controller side is not told the fault set: the plant publishes what
    /// a flight controller measures (`sensor_noise`), `detector_node` finds the
    /// failed motors, and the allocator and stabilizer read `detected_fault_set`
    /// (docs/detection.md). The launcher still injects on `fault_set`, which
    /// only the plant then obeys.
    #[arg(long)]
    pub detect: bool,
    /// Record every topic into this MCAP bag with `bag record` (if that binary is built).
    #[arg(long, value_name = "PATH")]
    pub record: Option<PathBuf>,
    /// Also start the Foxglove bridge (`multirotor_foxglove`) on this port of
    /// 127.0.0.1 (8765 when no port is given): watch and steer the flight
    /// from Foxglove or Lichtblick (docs/foxglove.md). SIGINT/SIGTERM then end
    /// the flight normally (summary, exit code 0 or 3).
    #[arg(long, value_name = "PORT", num_args = 0..=1, default_missing_value = "8765")]
    pub foxglove: Option<u16>,
    /// With `--foxglove`: the bridge also listens on this Unix socket
    /// (scripts/main_job.sh --foxglove relays to it from outside scripts/netns).
    #[arg(long, value_name = "PATH", requires = "foxglove")]
    pub foxglove_socket: Option<PathBuf>,
    /// Where the nodes' logs go (default: a new folder under the temp dir).
    #[arg(long, value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    fn is_lockstep(&self) -> bool {
        !self.realtime
    }
}

/// The bridge's ROS arguments for `--foxglove PORT`.
fn foxglove_args(port: u16, socket: Option<&std::path::Path>) -> Vec<String> {
    let mut a = vec!["--ros-args".into(), "-p".into(), format!("port:={port}")];
    if let Some(s) = socket {
        a.extend(["-p".into(), format!("unix_socket:={}", s.display())]);
    }
    a
}

/// The three nodes, the recorder with `--record`, the bridge with `--foxglove`.
/// `exes`: the nodes' executables in the order of `NODES`; `bag`: the
/// recorder's, if it was found; `foxglove`: the bridge's.
fn start_children(
    args: &Args,
    exes: &[PathBuf],
    bag: Option<&std::path::Path>,
    foxglove: Option<&std::path::Path>,
    log_dir: &std::path::Path,
) -> Result<Vec<Child>, (Vec<Child>, BoxError)> {
    let config = NodeConfig {
        frame: args.frame,
        vehicle: args.vehicle.as_ref().map(|v| {
            std::fs::canonicalize(v)
                .map(|p| p.to_string_lossy().into_owned())
                .unwrap_or_else(|_| v.clone())
        }),
        lockstep: args.is_lockstep(),
        active: !args.passive,
        stabilizer_state: args.is_lockstep().then(|| GATED_STATE.to_string()),
        drag: !args.no_drag,
        position_hold: !args.no_position_hold,
        detect: args.detect,
    };
    let mut children = Vec::new();
    let names = NODES.iter().chain(args.detect.then_some(&DETECTOR));
    for (n, exe) in names.zip(exes) {
        match multirotor_procs::spawn(exe, n, &config.ros_args(n), &[], log_dir) {
            Ok(c) => children.push(c),
            Err(e) => return Err((children, e)),
        }
    }
    if let Some(path) = &args.record {
        if let Some(bag) = bag {
            // the plant stamps everything with simulated time and publishes
            // it on /clock, in lockstep and in real time alike: log it so
            let record =
                ["record", "--use-sim-time", "-o", &path.to_string_lossy()].map(String::from);
            match multirotor_procs::spawn(bag, "bag", &record, &[], log_dir) {
                Ok(c) => children.push(c),
                Err(e) => return Err((children, e)),
            }
        } else {
            log::warn!("the bag tool (multirotor_bag) is not built: not recording");
        }
    }
    if let (Some(port), Some(exe)) = (args.foxglove, foxglove) {
        let a = foxglove_args(port, args.foxglove_socket.as_deref());
        match multirotor_procs::spawn(exe, "multirotor_foxglove", &a, &[], log_dir) {
            Ok(c) => children.push(c),
            Err(e) => return Err((children, e)),
        }
        eprintln!(
            "multirotor_launch: Foxglove bridge on ws://127.0.0.1:{port}{}",
            args.foxglove_socket
                .as_ref()
                .map(|s| format!(" and unix:{}", s.display()))
                .unwrap_or_default()
        );
    }
    Ok(children)
}

/// Fly, stop everything, print the summary; whether the vehicle held.
async fn run(args: Args) -> Result<bool, BoxError> {
    let frame = match &args.vehicle {
        Some(v) => multirotor_model::vehicle::load(v)?,
        None => multirotor_model::Frame::physical(args.frame),
    };
    let kind = frame.kind();
    let partial_given = args.degraded.is_some() || args.stuck.is_some();
    let failed = match &args.failed {
        Some(f) => f.clone(),
        None if partial_given => Vec::new(),
        None => vec![1],
    };
    let faults = FaultSet::from_list(kind, &failed)?;
    let pairs = |name: &str, v: &Option<String>| match v {
        Some(t) => multirotor_model::partial::parse_pairs(name, t),
        None => Ok(Vec::new()),
    };
    let partial = multirotor_model::PartialFaults::new(
        &frame,
        &faults,
        &pairs("degraded", &args.degraded)?,
        &pairs("stuck", &args.stuck)?,
    )?;
    if !(args.fail_at.is_finite() && args.duration.is_finite() && args.duration > 0.0) {
        return Err("--fail-at and --duration must be finite, --duration positive".into());
    }
    // the node packages are named after their one executable
    let mut wanted: Vec<(&str, &str)> = NODES.iter().map(|n| (*n, *n)).collect();
    if args.detect {
        wanted.push((DETECTOR, DETECTOR));
    }
    let exes = multirotor_procs::locate::executables(
        &wanted,
        "cargo build --release -p plant_node -p allocator_node -p stabilizer_node \
         -p multirotor_launch, or scripts/main_job.sh",
    )?;
    let bag = multirotor_procs::locate::executables(&[("multirotor_bag", "bag")], "")
        .ok()
        .and_then(|mut v| v.pop());
    let foxglove = match args.foxglove {
        Some(_) => Some(
            multirotor_procs::locate::executables(
                &[("multirotor_foxglove", "multirotor_foxglove")],
                "cargo build --release -p multirotor_foxglove",
            )?
            .pop()
            .ok_or("multirotor_foxglove not found")?,
        ),
        None => None,
    };
    let log_dir = multirotor_procs::log_dir(args.log_dir.as_deref(), "multirotor_launch")?;

    let mut shutdown = Shutdown::new()?;
    let (mut node, _) = NodeBuilder::new("multirotor_launch")
        .args(RosArgs::default())
        .build::<()>()?;
    let mut io = Topics::new(&mut node, args.detect)?;
    let mut children =
        match start_children(&args, &exes, bag.as_deref(), foxglove.as_deref(), &log_dir) {
            Ok(c) => c,
            Err((mut started, e)) => {
                multirotor_procs::stop(&mut started, Duration::from_secs(5)).await;
                return Err(e);
            }
        };
    let wall = Instant::now();
    let flown = Flight::fly(
        &args,
        &faults,
        &partial,
        &mut io,
        &mut children,
        &mut shutdown,
        &log_dir,
    )
    .await;
    let wall_s = wall.elapsed().as_secs_f64();
    let stopped = multirotor_procs::stop(&mut children, Duration::from_secs(5)).await;
    node.shutdown().await;
    let mut flight = flown?;
    // with the bridge a flight runs until the user stops it: a normal end
    let stopped_by_user = flight
        .error
        .as_deref()
        .is_some_and(|e| e.ends_with(flight::STOPPED_EARLY));
    if args.foxglove.is_some() && stopped_by_user {
        flight.error = None;
    }
    summary::print(
        &args, &faults, &partial, &flight, wall_s, &stopped, &log_dir,
    );
    if let Some(e) = flight.error {
        // main prints it (once)
        return Err(e.into());
    }
    Ok(summary::held(&flight, &args))
}

/// `multirotor_launch security ...`: the SROS2 keystore tool (no DDS).
#[derive(Parser, Debug)]
#[command(
    name = "multirotor_launch security",
    about = "Make an SROS2 keystore, enclaves and permissions (docs/security.md); opens no DDS"
)]
struct SecurityCli {
    #[command(subcommand)]
    cmd: SecurityCmd,
}

// the subcommands are `ros2 security`'s names (create_keystore, ...)
#[allow(clippy::enum_variant_names)]
#[derive(clap::Subcommand, Debug)]
enum SecurityCmd {
    /// The identity and permissions CAs (kept if present), the signed
    /// governance and every enclave of the shipped policy.
    CreateKeystore {
        /// The keystore (ROS_SECURITY_KEYSTORE).
        dir: PathBuf,
        #[command(flatten)]
        dates: TestDates,
    },
    /// One enclave (key, certificate, permissions from the shipped policy).
    CreateEnclave {
        /// The keystore.
        dir: PathBuf,
        /// The enclave, e.g. /operator.
        name: String,
        #[command(flatten)]
        dates: TestDates,
    },
    /// An enclave's permissions from a policy file in SROS2's format.
    CreatePermission {
        /// The keystore.
        dir: PathBuf,
        /// The enclave.
        name: String,
        /// The policy file.
        policy: PathBuf,
    },
}

/// For tests only (docs/security.md): certificates outside the default ten
/// years from now, e.g. expired or not yet valid ones. Hidden from `--help`.
#[derive(clap::Args, Debug)]
struct TestDates {
    /// The new certificates' notBefore, RFC 3339 (e.g. 2020-01-01T00:00:00Z);
    /// create-keystore: the new CAs' only.
    #[arg(long, hide = true, value_name = "RFC3339")]
    not_before: Option<String>,
    /// Their notAfter, RFC 3339.
    #[arg(long, hide = true, value_name = "RFC3339")]
    not_after: Option<String>,
}

impl TestDates {
    fn validity(&self) -> Result<keystore::Validity, keystore::KeystoreError> {
        keystore::Validity::parse(self.not_before.as_deref(), self.not_after.as_deref())
    }
}

fn security_main(args: impl Iterator<Item = std::ffi::OsString>) -> ExitCode {
    let cli = SecurityCli::parse_from(args);
    let done = match &cli.cmd {
        SecurityCmd::CreateKeystore { dir, dates } => dates
            .validity()
            .and_then(|v| keystore::create_keystore(dir, &v))
            .map(|made| {
                println!(
                    "keystore {}: {} enclaves ({})",
                    dir.display(),
                    made.len(),
                    made.join(", ")
                )
            }),
        SecurityCmd::CreateEnclave { dir, name, dates } => dates
            .validity()
            .and_then(|v| keystore::create_enclave(dir, name, &v))
            .map(|()| println!("enclave {name} in {}", dir.display())),
        SecurityCmd::CreatePermission { dir, name, policy } => {
            keystore::create_permission(dir, name, policy)
                .map(|()| println!("permissions of {name} in {}", dir.display()))
        }
    };
    match done {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("multirotor_launch security: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `multirotor_launch pub ...` / `echo ...` (src/operator.rs).
fn operator_main(publish: bool, args: impl Iterator<Item = std::ffi::OsString>) -> ExitCode {
    let what = if publish {
        "multirotor_launch pub"
    } else {
        "multirotor_launch echo"
    };
    let run = || -> Result<bool, BoxError> {
        if publish {
            operator::publish(operator::PubArgs::parse_from(args)).map(|()| true)
        } else {
            operator::echo(operator::EchoArgs::parse_from(args))
        }
    };
    if let Err(code) =
        multirotor_procs::require_netns(what, "run it as scripts/netns multirotor_launch ...")
    {
        return code;
    }
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(e) => {
            eprintln!("{what}: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let mut argv = std::env::args_os();
    if std::env::args_os().nth(1).is_some_and(|a| a == "security") {
        let program = argv.next().unwrap_or_default();
        argv.next();
        let mut name = program;
        name.push(" security");
        return security_main(std::iter::once(name).chain(argv));
    }
    let sub = std::env::args_os().nth(1);
    if let Some(which) = sub.filter(|a| a == "pub" || a == "echo") {
        let program = argv.next().unwrap_or_default();
        argv.next();
        let mut name = program;
        name.push(" ");
        name.push(&which);
        return operator_main(which == "pub", std::iter::once(name).chain(argv));
    }
    let args = Args::parse();
    if let Err(code) = multirotor_procs::require_netns(
        "multirotor_launch",
        "run scripts/main_job.sh or scripts/netns cargo run --release -p multirotor_launch",
    ) {
        return code;
    }
    if let Some(d) = args.domain_id {
        // before any thread exists: the children inherit it
        std::env::set_var("ROS_DOMAIN_ID", d.to_string());
    }
    let rt = match multirotor_ros::runtime::runtime("multirotor_launch", 2) {
        Ok(rt) => rt,
        Err(code) => return code,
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
