//! The one-shot calculators of the node binaries (INTERFACES.md, "Command
//! line"): argument groups shared by `allocator_node solve`,
//! `stabilizer_node gain` and `plant_node simulate`, and their JSON reports.
//! No DDS. Enabled by the `cli` feature.

use clap::Args;
use serde_json::{json, Value};

use crate::allocation::{Allocation, Allocator, FaultType, FlightState};
use crate::dynamics::Dynamics;
use crate::error::ModelError;
use crate::fault::FaultSet;
use crate::feedback::Saturation;
use crate::frame::{Frame, FrameKind};
use crate::gain::{design, GainDesign, PolePair, Poles, DEFAULT_ALTITUDE_POLES};
use crate::linearize::{linearize, OperatingPoint, NX};
use crate::scenario::{run, Scenario, StabilizerConfig};

/// `--frame`, a parameter file, motor limits and lag.
#[derive(Debug, Clone, Args)]
pub struct FrameArgs {
    /// quad, hexa or octo (Tables 5.1–5.3).
    #[arg(long, default_value = "hexa")]
    pub frame: FrameKind,
    /// JSON file with custom parameters: {"frame": "hexa", "mass": .., "inertia": [..], "arm": .., "k_f": .., "k_m": .., "u_max": ..}.
    #[arg(long, value_name = "FILE")]
    pub frame_file: Option<std::path::PathBuf>,
    /// Smallest motor input (rpm²); -1e12 disables the clamp.
    #[arg(long, allow_hyphen_values = true)]
    pub u_min: Option<f64>,
    /// Largest motor input (rpm²); default 10000² = 1e8.
    #[arg(long, allow_hyphen_values = true)]
    pub u_max: Option<f64>,
    /// First-order motor lag time constant (s); 0 as in the thesis.
    #[arg(long)]
    pub motor_time_constant: Option<f64>,
    /// Failed motors, 1-based, comma separated (e.g. 1,3).
    #[arg(long, value_delimiter = ',', value_name = "MOTORS")]
    pub failed: Vec<u32>,
}

impl FrameArgs {
    pub fn frame(&self) -> Result<Frame, ModelError> {
        let mut frame = match &self.frame_file {
            Some(path) => {
                let text =
                    std::fs::read_to_string(path).map_err(|e| ModelError::InvalidParameter {
                        name: "frame-file".into(),
                        reason: format!("{}: {e}", path.display()),
                    })?;
                Frame::from_json(&text)?
            }
            None => Frame::thesis(self.frame),
        };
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
        FaultSet::new(frame.kind(), &self.failed)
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
    /// Default: yaw -4,-2; pitch, roll -20,-10.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "POLES"
    )]
    pub poles: Vec<f64>,
    /// Altitude poles (with altitude hold).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "POLES"
    )]
    pub altitude_poles: Vec<f64>,
    /// LQR instead of poles: 8 state weights (ψ θ φ ψ̇ θ̇ φ̇ r3 ṙ3).
    #[arg(long, value_delimiter = ',', value_name = "Q")]
    pub lqr_q: Vec<f64>,
    /// LQR input weight on δu/u_max.
    #[arg(long, default_value_t = 100.0)]
    pub lqr_r: f64,
}

impl GainArgs {
    pub fn design(&self) -> Result<GainDesign, ModelError> {
        if !self.lqr_q.is_empty() {
            let q: [f64; NX] =
                self.lqr_q
                    .as_slice()
                    .try_into()
                    .map_err(|_| ModelError::InvalidParameter {
                        name: "lqr-q".into(),
                        reason: format!("give {NX} weights, got {}", self.lqr_q.len()),
                    })?;
            return Ok(GainDesign::Lqr(crate::gain::LqrWeights {
                q,
                r: self.lqr_r,
            }));
        }
        let altitude = match self.altitude_poles.as_slice() {
            [] => DEFAULT_ALTITUDE_POLES,
            [a, b] => PolePair(*a, *b),
            other => {
                return Err(ModelError::InvalidParameter {
                    name: "altitude-poles".into(),
                    reason: format!("give 2 poles, got {}", other.len()),
                })
            }
        };
        let poles = if self.poles.is_empty() {
            let mut p = Poles::default_poles();
            p.altitude = altitude;
            p.validate()?;
            p
        } else {
            Poles::parse(&self.poles, altitude)?
        };
        Ok(GainDesign::Poles(poles))
    }
}

fn fault_type_label(a: &Allocation) -> &'static str {
    a.fault_type.label()
}

/// The JSON of `allocator_node solve`.
pub fn allocation_json(a: &Allocation) -> Value {
    json!({
        "frame": a.frame.name(),
        "failed_motors": a.fault_set.failed_motors(),
        "fault_type": fault_type_label(a),
        "case": if a.is_line_case() { Some("D") } else { None },
        "rpm": a.rpm(),
        "u": a.u_vec(),
        "psi_ddot": a.psi_ddot,
        "method": a.method.map(|m| match m {
            crate::allocation::Method::ThesisQ => "thesis_q",
            crate::allocation::Method::LargestMargin => "largest_margin",
        }),
        "margin": if a.is_feasible() { Some(a.margin) } else { None },
        "condition_number": finite_or_null(a.condition_number()),
        "message": a.message,
    })
}

fn finite_or_null(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// `allocator_node solve`.
pub fn solve(frame: &FrameArgs, flight: &FlightArgs) -> Result<Value, ModelError> {
    let f = frame.frame()?;
    let faults = frame.fault_set(&f)?;
    let a = Allocator::new(f, faults)?.solve(&flight.flight_state())?;
    Ok(allocation_json(&a))
}

/// `stabilizer_node gain`: K at the operating point the allocation of the
/// flight state defines. Without `altitude_hold`, the thesis's 6-state K.
pub fn gain(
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
    let states = crate::linearize::controlled_states(rows, altitude_hold);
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
                "gain_cols_states": crate::dynamics::STATE_NAMES.iter().take(6).chain(["r3", "r3_dot"].iter()).take(c).collect::<Vec<_>>(),
                "poles": g.poles.iter().map(|p| [p.re, p.im]).collect::<Vec<_>>(),
                "u_op": a.u_vec(),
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

/// Arguments of `plant_node simulate` beyond frame, fault set and flight state.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Time (s) at which the failed motors stop; without it they are failed from t = 0.
    #[arg(long)]
    pub fail_at: Option<f64>,
    /// Simulated time (s).
    #[arg(long, default_value_t = 1.0)]
    pub duration: f64,
    /// RK4 step (s); the control law is updated every step.
    #[arg(long, default_value_t = 1e-4)]
    pub step: f64,
    /// Initial yaw offset from the operating point (rad).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub dpsi0: f64,
    /// Initial pitch offset (rad).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub dtheta0: f64,
    /// Initial roll offset (rad).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub dphi0: f64,
    /// Close the loop with the state feedback of Theorems 7, 8 (else feed-forward only, as chapter 5).
    #[arg(long)]
    pub stabilize: bool,
    /// Stabilize the rotation only, as the thesis does (no altitude hold).
    #[arg(long)]
    pub no_altitude_hold: bool,
    /// What to do when the feedback leaves the motor limits.
    #[arg(long, value_enum, default_value = "prioritized")]
    pub saturation: SaturationArg,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SaturationArg {
    /// Keep thrust, pitch, roll before yaw.
    Prioritized,
    /// Clamp each motor.
    Clamp,
}

/// `plant_node simulate`: the whole loop in one process.
pub fn simulate(
    frame: &FrameArgs,
    flight: &FlightArgs,
    gain: &GainArgs,
    sim: &SimulateArgs,
) -> Result<Value, ModelError> {
    let f = frame.frame()?;
    let faults = frame.fault_set(&f)?;
    let mut sc = Scenario::new(f, faults);
    sc.fail_at = sim.fail_at;
    sc.flight_state = flight.flight_state();
    sc.duration = sim.duration;
    sc.step = sim.step;
    sc.initial_offset = [sim.dpsi0, sim.dtheta0, sim.dphi0];
    if sim.stabilize {
        sc.stabilizer = Some(StabilizerConfig {
            design: gain.design()?,
            altitude_hold: !sim.no_altitude_hold,
            saturation: match sim.saturation {
                SaturationArg::Prioritized => Saturation::Prioritized,
                SaturationArg::Clamp => Saturation::Clamp,
            },
            hold_one_sided_yaw: true,
        });
    }
    // a progress bar for long runs when a person watches stderr
    let steps = (sc.duration / sc.step).round() as u64;
    let bar =
        (steps >= 200_000 && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
            let b = indicatif::ProgressBar::new(steps);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "simulate {bar:40} {pos}/{len} steps, {eta} left",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
    let mut n = 0u64;
    let r = run(&sc, |_| {
        n += 1;
        if let Some(b) = &bar {
            if n.is_multiple_of(10_000) {
                b.set_position(n);
            }
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let s = r.final_state;
    Ok(json!({
        "final": {
            "t": r.t,
            "psi": s.x[0], "theta": s.x[1], "phi": s.x[2],
            "psi_dot": s.xdot[0], "theta_dot": s.xdot[1], "phi_dot": s.xdot[2],
            "position": s.r, "velocity": s.rdot,
            "rpm": r.rpm,
        },
        "fault_type": r.allocation.fault_type.label(),
        "feasible": r.allocation.fault_type != FaultType::Infeasible,
        "allocation_message": r.allocation.message,
        "stabilizer_error": r.stabilizer_error,
        "max_attitude_deviation": r.max_attitude_deviation,
        "max_altitude_deviation": r.max_altitude_deviation,
        "steps": r.steps,
        "saturated_steps": r.saturated_steps,
        "degraded_steps": r.degraded_steps,
    }))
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
