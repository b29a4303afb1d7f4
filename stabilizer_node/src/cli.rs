//! The command line of the `stabilizer_node` binary: with no subcommand it
//! runs the ROS 2 node ([`crate::node`]); `gain` is the one-shot calculator.

use std::process::ExitCode;

use clap::Subcommand;
use multirotor_cli::{Calculator, FlightArgs, FrameArgs, GainArgs, NodeCli};
use multirotor_model::{
    dynamics::STATE_NAMES,
    gain::design,
    linearize::{controlled_states, linearize},
    Allocator, Dynamics, ModelError, OperatingPoint,
};
use serde_json::{json, Value};

/// The command line of `stabilizer_node` (`Cli::parse_args`, `Cli::clap_command`).
pub type Cli = NodeCli<Command>;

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

impl Calculator for Command {
    const BINARY: &'static str = "stabilizer_node";
    const ABOUT: &'static str = "State-feedback stabilizer at the operating point (Theorems 7, 8)";

    fn label(&self) -> &'static str {
        "stabilizer_node gain"
    }

    fn json(&self) -> bool {
        match self {
            Command::Gain { json, .. } => *json,
        }
    }

    fn run(&self) -> Result<Value, ModelError> {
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
    multirotor_cli::main::<Command>(crate::node::main)
}
