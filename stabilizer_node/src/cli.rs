//! The command line of the `stabilizer_node` binary: with no subcommand it
//! runs the ROS 2 node ([`crate::node`]); `gain` is the one-shot calculator.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use multirotor_cli::{report, FlightArgs, FrameArgs, GainArgs};
use multirotor_model::{
    dynamics::STATE_NAMES,
    gain::design,
    linearize::{controlled_states, linearize},
    Allocator, Dynamics, ModelError, OperatingPoint,
};
use serde_json::{json, Value};

/// `stabilizer_node [gain ...] [--ros-args ...]`.
#[derive(Debug, Parser)]
#[command(
    name = "stabilizer_node",
    version,
    about = "State-feedback stabilizer at the operating point (Theorems 7, 8)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The one-shot calculators.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Compute K once and print it with the closed-loop poles (no DDS).
    Gain {
        #[command(flatten)]
        frame: FrameArgs,
        #[command(flatten)]
        flight: FlightArgs,
        #[command(flatten)]
        gain: GainArgs,
        /// Add altitude and vertical speed to the thesis's six states.
        #[arg(long)]
        altitude_hold: bool,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

impl Command {
    /// Compute the report (no DDS, no output).
    pub fn run(&self) -> Result<Value, ModelError> {
        match self {
            Command::Gain {
                frame,
                flight,
                gain,
                altitude_hold,
                ..
            } => gain_json(frame, flight, gain, *altitude_hold),
        }
    }

    /// Compute and print the report; the exit code.
    pub fn report(&self) -> ExitCode {
        match self {
            Command::Gain { json, .. } => report(self.run(), *json, "stabilizer_node gain"),
        }
    }
}

/// `stabilizer_node gain`: K at the operating point the allocation of the
/// flight state defines. Without `altitude_hold`, the thesis's 6-state K.
pub fn gain_json(
    frame: &FrameArgs,
    flight: &FlightArgs,
    gain: &GainArgs,
    altitude_hold: bool,
) -> Result<Value, ModelError> {
    let f = frame.frame()?;
    let faults = frame.fault_set(&f)?;
    let a = Allocator::new(f.clone(), faults)?.solve(&flight.flight_state())?;
    let (Some(op), Some(rows)) = (OperatingPoint::from_allocation(&a), a.rows) else {
        return Err(ModelError::Infeasible(a.message));
    };
    let lin = linearize(&Dynamics::new(f, faults)?, &op)?;
    let states = controlled_states(rows, altitude_hold);
    match design(&lin, rows, &gain.design()?, altitude_hold) {
        Ok(g) => {
            let (r, c, k) = g.reduced();
            let rows_json: Vec<Vec<f64>> = (0..r).map(|i| k[i * c..(i + 1) * c].to_vec()).collect();
            Ok(json!({
                "controllable": true,
                "rank": g.rank,
                "required_rank": states.len(),
                "fault_type": a.fault_type.label(),
                "gain": rows_json,
                "gain_rows_motors": g.remaining.iter().map(|j| j + 1).collect::<Vec<_>>(),
                "gain_cols_states": STATE_NAMES.iter().take(6).chain(["r3", "r3_dot"].iter()).take(c).collect::<Vec<_>>(),
                "poles": g.poles.iter().map(|p| [p.re, p.im]).collect::<Vec<_>>(),
                "u_op": a.u_vec(),
                "psi_dot_equilibrium": a.psi_dot_equilibrium_or_zero(),
                "spinning": op.is_spinning(),
            }))
        }
        Err(ModelError::Uncontrollable {
            rank,
            required,
            reason,
        }) => Ok(json!({
            "controllable": false,
            "rank": rank,
            "required_rank": required,
            "fault_type": a.fault_type.label(),
            "gain": Vec::<Vec<f64>>::new(),
            "poles": Vec::<[f64; 2]>::new(),
            "message": reason,
        })),
        Err(e) => Err(e),
    }
}

/// The `stabilizer_node` binary.
pub fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args("stabilizer_node") {
        Ok(x) => x,
        Err(code) => return code,
    };
    match Cli::try_parse_from(own) {
        Ok(Cli { command: Some(c) }) => c.report(),
        Ok(Cli { command: None }) => crate::node::main(ros),
        Err(e) => e.exit(),
    }
}
