//! The command-line argument groups the node binaries share (`--frame`,
//! the motor limits, the fault set, the flight state, the gain design) and
//! how a one-shot calculator prints its result. The calculators themselves
//! live in each node crate's `cli` module (`allocator_node solve`,
//! `stabilizer_node gain`, `plant_node simulate`). No DDS.

use std::process::ExitCode;

use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use multirotor_model::{FaultSet, FlightState, Frame, FrameKind, GainDesign, ModelError, Poles};
use multirotor_ros::RosArgs;
use serde_json::Value;

/// A node binary's command line: one of its calculators `C`, or none (then
/// the binary runs the ROS 2 node with the `--ros-args` part).
#[derive(Debug, Parser)]
#[command(version)]
pub struct NodeCli<C: Subcommand> {
    #[command(subcommand)]
    pub command: Option<C>,
}

impl<C: Subcommand + Calculator> NodeCli<C> {
    /// The clap command of the binary, with its name and `about` line.
    pub fn clap_command() -> clap::Command {
        Self::command()
            .name(C::BINARY)
            .bin_name(C::BINARY)
            .about(C::ABOUT)
    }

    /// Parse the binary's own arguments (the ROS ones split off), as `main`
    /// does.
    pub fn parse_args(args: impl IntoIterator<Item = String>) -> Result<Self, clap::Error> {
        let m = Self::clap_command().try_get_matches_from(args)?;
        Self::from_arg_matches(&m)
    }
}

/// The one-shot calculators of a node binary (no DDS).
pub trait Calculator {
    /// The binary (`allocator_node` ...).
    const BINARY: &'static str;
    /// The `about` line of its `--help`.
    const ABOUT: &'static str;
    /// `allocator_node solve` etc., for error messages.
    fn label(&self) -> &'static str;
    /// `--json` was given.
    fn json(&self) -> bool;
    /// Compute the report (prints nothing).
    fn run(&self) -> Result<Value, ModelError>;
    /// Compute and print the report ([`report`]); the exit code.
    fn report(&self) -> ExitCode {
        report(self.run(), self.json(), self.label())
    }
}

/// What the `main` of a node binary does: split off the ROS arguments,
/// parse the rest; a calculator runs and prints, else `node` runs the ROS 2
/// node until SIGINT/SIGTERM.
pub fn main<C: Subcommand + Calculator>(node: fn(RosArgs) -> ExitCode) -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args(C::BINARY) {
        Ok(x) => x,
        Err(code) => return code,
    };
    match NodeCli::<C>::parse_args(own) {
        Ok(NodeCli { command: Some(c) }) => c.report(),
        Ok(NodeCli { command: None }) => node(ros),
        Err(e) => e.exit(),
    }
}

/// `--frame`, a parameter file, motor limits and lag.
#[derive(Debug, Clone, Args)]
pub struct FrameArgs {
    /// quad, hexa or octo (Tables 5.1–5.3); default hexa. Not with --vehicle.
    #[arg(long)]
    pub frame: Option<FrameKind>,
    /// A vehicle: a vehicle file (YAML, any rotor layout, docs/vehicle.md),
    /// a built-in name (quad, hexa, octo, hexa-ppnnpn), or an old JSON frame
    /// file (`--frame-file` is this flag). The flags below override the
    /// file's limits and motor lag; not with --frame.
    #[arg(long, value_name = "FILE|NAME", alias = "frame-file")]
    pub vehicle: Option<String>,
    /// Smallest motor input (rpm²); -1e12 disables the clamp.
    #[arg(long, allow_hyphen_values = true)]
    pub u_min: Option<f64>,
    /// Largest motor input (rpm²); default 10000² = 1e8.
    #[arg(long, allow_hyphen_values = true)]
    pub u_max: Option<f64>,
    /// First-order motor lag time constant (s); default 0.03 (the physical
    /// model, docs/physics.md), 0 = instantaneous motors as in the thesis.
    #[arg(long)]
    pub motor_time_constant: Option<f64>,
    /// The thesis's drag-free model: no rotor or body drag (docs/physics.md).
    /// With `--motor-time-constant 0` too, exactly the thesis's equations.
    #[arg(long)]
    pub no_drag: bool,
    /// Failed motors, 1-based, comma separated (e.g. 1,3).
    #[arg(long, value_delimiter = ',', value_name = "MOTORS")]
    pub failed: Vec<u32>,
    /// Motor spin directions, one letter a motor: P turns as the thesis's
    /// motor 1, N the other way (default: the thesis's PNPN…; e.g. PPNNPN,
    /// the fault-tolerant hexa of docs/sweep.md).
    #[arg(long, value_name = "PATTERN")]
    pub spin_pattern: Option<multirotor_model::SpinPattern>,
}

impl FrameArgs {
    pub fn frame(&self) -> Result<Frame, ModelError> {
        let mut frame =
            match (&self.vehicle, self.frame) {
                (Some(_), Some(_)) => return Err(ModelError::InvalidParameter {
                    name: "vehicle".into(),
                    reason:
                        "give --frame or --vehicle, not both (a vehicle file has its own layout)"
                            .into(),
                }),
                (Some(v), None) => multirotor_model::vehicle::load(v)?,
                (None, kind) => Frame::physical(kind.unwrap_or(FrameKind::Hexa)),
            };
        if self.no_drag {
            frame = frame.with_drag(None)?;
        }
        if let Some(p) = self.spin_pattern {
            frame = frame.with_spin_pattern(Some(p))?;
        }
        if self.u_min.is_some() || self.u_max.is_some() {
            let p = *frame.params();
            frame =
                frame.with_limits(self.u_min.unwrap_or(p.u_min), self.u_max.unwrap_or(p.u_max))?;
        }
        if let Some(tau) = self.motor_time_constant {
            frame = frame.with_motor_time_constant(tau)?;
        }
        Ok(frame)
    }
    pub fn fault_set(&self, frame: &Frame) -> Result<FaultSet, ModelError> {
        FaultSet::from_list(frame.kind(), &self.failed)
    }
}

/// The commanded flight state (Table 4.1).
#[derive(Debug, Clone, Args)]
pub struct FlightArgs {
    /// Pitch to hold (rad).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub theta: f64,
    /// Roll to hold (rad).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub phi: f64,
    /// Yaw acceleration (rad/s²).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub psi_ddot: f64,
    /// Pitch acceleration (rad/s²).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub theta_ddot: f64,
    /// Roll acceleration (rad/s²).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub phi_ddot: f64,
    /// Vertical acceleration (m/s²), 0 = constant altitude.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub c: f64,
}

impl FlightArgs {
    pub fn flight_state(&self) -> FlightState {
        FlightState {
            theta: self.theta,
            phi: self.phi,
            psi_ddot: self.psi_ddot,
            theta_ddot: self.theta_ddot,
            phi_ddot: self.phi_ddot,
            c: self.c,
        }
    }
}

/// How the stabilizer's gain is designed.
#[derive(Debug, Clone, Args)]
pub struct GainArgs {
    /// Closed-loop poles: two (every attitude axis) or six (yaw, pitch, roll pairs).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "POLES",
        default_values_t = default_poles()
    )]
    pub poles: Vec<f64>,
    /// Altitude poles (with altitude hold).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "POLES",
        default_values_t = default_altitude_poles()
    )]
    pub altitude_poles: Vec<f64>,
    /// LQR instead of poles: 8 state weights (ψ θ φ ψ̇ θ̇ φ̇ r3 ṙ3).
    #[arg(long, value_delimiter = ',', value_name = "Q")]
    pub lqr_q: Vec<f64>,
    /// LQR input weight on δu/u_max.
    #[arg(long, default_value_t = 100.0)]
    pub lqr_r: f64,
}

/// The default attitude poles, as a list: yaw −4, −2; pitch −20, −10;
/// roll −20, −10 ([`Poles::default_poles`]).
fn default_poles() -> Vec<f64> {
    Poles::default_poles().attitude_list()
}

/// The default altitude poles, as a list
/// ([`multirotor_model::gain::DEFAULT_ALTITUDE_POLES`]).
fn default_altitude_poles() -> Vec<f64> {
    let p = multirotor_model::gain::DEFAULT_ALTITUDE_POLES;
    vec![p.0, p.1]
}

impl GainArgs {
    /// The design: LQR when `--lqr-q` is given, else the poles
    /// ([`GainDesign::parse`]).
    pub fn design(&self) -> Result<GainDesign, ModelError> {
        let lqr = (!self.lqr_q.is_empty()).then_some((self.lqr_q.as_slice(), self.lqr_r));
        GainDesign::parse(&self.poles, &self.altitude_poles, lqr)
    }
}

/// Print a calculator's result — JSON on stdout (pretty without `--json`) —
/// or its error as one line on stderr, and give the exit code.
pub fn report(
    result: Result<Value, ModelError>,
    as_json: bool,
    what: &str,
) -> std::process::ExitCode {
    match result {
        Ok(value) => {
            if as_json {
                println!("{value}");
            } else {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&value).unwrap_or_default()
                );
            }
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{what}: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
