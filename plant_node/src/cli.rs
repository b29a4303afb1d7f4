//! The command line of the `plant_node` binary: with no subcommand it runs
//! the ROS 2 node ([`crate::node`]); `simulate` runs the whole loop
//! (allocation, feedback, plant) in one process without DDS; `sweep` flies
//! every fault set of a frame through it ([`crate::sweep`]).

use std::process::ExitCode;

use clap::{Args, Subcommand};
use multirotor_cli::{Calculator, FlightArgs, FrameArgs, GainArgs, NodeCli};
use multirotor_model::{
    scenario::{run, Scenario, StabilizerConfig},
    wind::Turbulence,
    AttitudeChart, FaultType, Mismatch, ModelError, PolePair, PositionParams, Saturation,
};
use serde_json::{json, Value};

/// The command line of `plant_node` (`Cli::parse_args`, `Cli::clap_command`).
pub type Cli = NodeCli<Command>;

/// The one-shot calculators.
// parsed once per process: the size of a variant does not matter
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Integrate the whole loop in one process and print the final state (no DDS).
    Simulate {
        #[command(flatten)]
        frame: FrameArgs,
        #[command(flatten)]
        flight: FlightArgs,
        #[command(flatten)]
        gain: GainArgs,
        #[command(flatten)]
        sim: SimulateArgs,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The fault-tolerance map: fly every fault set of the frames from the
    /// standard disturbances, in parallel; CSV, JSON summary, PNG (no DDS).
    Sweep(crate::sweep::SweepCommand),
    /// Vehicle files (docs/vehicle.md): import one from a Gazebo SDF model or
    /// PX4 parameters, or show a vehicle (a built-in one too) as a file (no DDS).
    #[command(subcommand)]
    Vehicle(VehicleCommand),
}

/// `plant_node vehicle …`.
#[derive(Debug, Clone, Subcommand)]
pub enum VehicleCommand {
    /// Import FILE (format told from the content: a Gazebo SDF model with
    /// MulticopterMotorModel plugins, a PX4 airframe or a QGroundControl
    /// .params export) and write a vehicle file.
    Import {
        /// The SDF, airframe or .params file.
        file: std::path::PathBuf,
        /// Where to write the vehicle file (default: stdout).
        #[arg(short, long)]
        output: Option<std::path::PathBuf>,
        /// Mass (kg): required for PX4 parameters, which have none.
        #[arg(long)]
        mass: Option<f64>,
        /// Principal inertia Ixx,Iyy,Izz (kg m²): required for PX4 parameters.
        #[arg(long, value_delimiter = ',')]
        inertia: Vec<f64>,
        /// The rotor speed at full command (rpm): required for PX4 parameters.
        #[arg(long)]
        max_rpm: Option<f64>,
        /// Print a JSON summary (hover speed, u/u_max, thrust-to-weight) instead of the file.
        #[arg(long)]
        json: bool,
    },
    /// Print a vehicle (a file or a built-in name) as a vehicle file, or with
    /// --json its summary.
    Show {
        /// A vehicle file or a built-in name (quad, hexa, octo, hexa-ppnnpn).
        vehicle: String,
        #[arg(long)]
        json: bool,
    },
}

/// A vehicle's figures: motor count, hover input and speed, thrust-to-weight.
pub fn vehicle_summary(frame: &multirotor_model::Frame) -> Value {
    let p = frame.params();
    let u = frame.hover_u();
    let vertical: f64 = frame.s_tra().row(2).sum();
    json!({
        "name": frame.label(),
        "motors": frame.motors(),
        "mass": p.mass,
        "inertia": p.inertia,
        "k_f": p.k_f,
        "k_m": p.k_m,
        "u_max": p.u_max,
        "hover_u": u,
        "hover_rpm": u.sqrt(),
        "hover_rad_s": u.sqrt() * multirotor_model::aero::RPM_TO_RAD_S,
        "hover_fraction_of_u_max": u / p.u_max,
        "thrust_to_weight": vertical * p.u_max / (p.mass * p.g),
        "motor_time_constant": p.motor_time_constant,
        "drag": p.drag.map(|d| json!({"k_d": d.k_d, "k_z": d.k_z, "c_d": d.c_d})),
        "spin_pattern": frame.spin_pattern().to_string(),
        "s_rot": (0..3).map(|i| (0..frame.motors()).map(|j| frame.s_rot()[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
    })
}

fn run_vehicle(c: &VehicleCommand) -> Result<Value, ModelError> {
    match c {
        VehicleCommand::Import {
            file,
            output,
            mass,
            inertia,
            max_rpm,
            json,
        } => {
            let inertia = match inertia.as_slice() {
                [] => None,
                [a, b, c] => Some([*a, *b, *c]),
                other => {
                    return Err(ModelError::InvalidParameter {
                        name: "--inertia".into(),
                        reason: format!("give three values Ixx,Iyy,Izz, got {}", other.len()),
                    })
                }
            };
            let spec = crate::vehicle::import(
                file,
                crate::vehicle::px4::Px4Extra {
                    mass: *mass,
                    inertia,
                    max_rpm: *max_rpm,
                },
            )?;
            let text = spec.to_yaml();
            if let Some(out) = output {
                std::fs::write(out, &text).map_err(|e| ModelError::InvalidParameter {
                    name: "--output".into(),
                    reason: format!("{}: {e}", out.display()),
                })?;
            }
            let frame = spec.frame()?;
            if *json || output.is_some() {
                Ok(vehicle_summary(&frame))
            } else {
                Ok(Value::String(text))
            }
        }
        VehicleCommand::Show { vehicle, json } => {
            let frame = multirotor_model::vehicle::load(vehicle)?;
            if *json {
                Ok(vehicle_summary(&frame))
            } else {
                Ok(Value::String(
                    multirotor_model::vehicle::VehicleSpec::of_frame(&frame).to_yaml(),
                ))
            }
        }
    }
}

impl Calculator for Command {
    const BINARY: &'static str = "plant_node";
    const ABOUT: &'static str = "Multirotor plant: Euler-angle state equations (Theorems 1, 2)";

    fn label(&self) -> &'static str {
        match self {
            Command::Simulate { .. } => "plant_node simulate",
            Command::Sweep(_) => "plant_node sweep",
            Command::Vehicle(VehicleCommand::Import { .. }) => "plant_node vehicle import",
            Command::Vehicle(VehicleCommand::Show { .. }) => "plant_node vehicle show",
        }
    }

    fn json(&self) -> bool {
        match self {
            Command::Simulate { json, .. } => *json,
            Command::Sweep(s) => s.json(),
            Command::Vehicle(VehicleCommand::Import { json, output, .. }) => {
                *json || output.is_some()
            }
            Command::Vehicle(VehicleCommand::Show { json, .. }) => *json,
        }
    }

    /// The sweep prints its own table; simulate its JSON.
    fn report(&self) -> ExitCode {
        match self {
            Command::Sweep(s) => s.report(),
            Command::Vehicle(_) if !self.json() => match self.run() {
                Ok(Value::String(text)) => {
                    print!("{text}");
                    ExitCode::SUCCESS
                }
                other => multirotor_cli::report(other, false, self.label()),
            },
            _ => multirotor_cli::report(self.run(), self.json(), self.label()),
        }
    }

    fn run(&self) -> Result<Value, ModelError> {
        match self {
            Command::Simulate {
                frame,
                flight,
                gain,
                sim,
                ..
            } => simulate(frame, flight, gain, sim),
            Command::Sweep(s) => s.run(),
            Command::Vehicle(c) => run_vehicle(c),
        }
    }
}

/// Arguments of `plant_node simulate` beyond frame, fault set and flight state.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Time (s) at which the failed motors stop; without it they are failed from t = 0.
    #[arg(long)]
    pub fail_at: Option<f64>,
    /// Motors that give only part of their thrust and moment: MOTOR:EFFECTIVENESS,…
    /// with each effectiveness in (0, 1), e.g. 3:0.6,5:0.8 (docs/partial_faults.md).
    #[arg(long, value_name = "M:ETA,...")]
    pub degraded: Option<String>,
    /// Motors stuck at a speed whatever they are commanded: MOTOR:RPM,…, e.g. 2:5130.
    #[arg(long, value_name = "M:RPM,...")]
    pub stuck: Option<String>,
    /// Time (s) from which --degraded and --stuck act (the allocator and
    /// stabilizer are told then); without it from t = 0.
    #[arg(long)]
    pub degraded_at: Option<f64>,
    /// A failed motor spins down with this time constant (s: from hover speed to
    /// half of it; 0.15 is the thesis's rotors, docs/partial_faults.md); 0, the
    /// default, stops it at once.
    #[arg(long, default_value_t = 0.0)]
    pub failed_motor_time_constant: f64,
    /// The spin-down time constant the controller assumes (s): it predicts the
    /// failed rotors' decay and has the others oppose it; without it the
    /// plant's (--failed-motor-time-constant), 0: it assumes they stop at once.
    #[arg(long)]
    pub assumed_failed_motor_time_constant: Option<f64>,
    /// The controller reads the failed rotors' speeds from ESC telemetry
    /// instead of predicting their spin-down (no time constant assumed).
    #[arg(long)]
    pub esc_telemetry: bool,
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
    /// Initial position (m, world x,y,z; z ≥ 0 with the ground). Default 0,0,3.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "X,Y,Z"
    )]
    pub initial_position: Vec<f64>,
    /// Initial body rates Ω = (p, q, r) (rad/s): an upset, with any angle offsets.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "P,Q,R"
    )]
    pub omega0: Vec<f64>,
    /// Close the loop with the state feedback of Theorems 7, 8 (else feed-forward only, as chapter 5).
    #[arg(long)]
    pub stabilize: bool,
    /// Stabilize the rotation only, as the thesis does (no altitude hold).
    #[arg(long)]
    pub no_altitude_hold: bool,
    /// What to do when the feedback leaves the motor limits.
    #[arg(long, value_enum, default_value = "prioritized")]
    pub saturation: SaturationArg,
    /// Free space, as in the thesis: no ground at r3 = 0.
    #[arg(long)]
    pub no_ground: bool,
    /// Constant wind (m/s, inertial x,y,z); acts through the drag.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "X,Y,Z"
    )]
    pub wind: Vec<f64>,
    /// Seed of Dryden turbulence about the wind (none: steady wind).
    #[arg(long)]
    pub turbulence_seed: Option<u64>,
    /// Turbulence intensity (MIL-HDBK-1797: W20 = 15, 30, 45 kt) about the
    /// wind; without it W20 is the wind's speed. Seed 0 unless given.
    #[arg(long, value_enum)]
    pub turbulence: Option<TurbulenceArg>,
    /// A "1 − cos" gust on top of the wind: from T (s) for DURATION (s),
    /// peak X,Y,Z (m/s, world frame) at the middle; repeat for more.
    #[arg(long, allow_hyphen_values = true, value_name = "T,DURATION,X,Y,Z")]
    pub gust: Vec<String>,
    /// Keep trying when the stabilizer cannot hold (no landing).
    #[arg(long)]
    pub no_landing: bool,
    /// No upset recovery: Theorem 8's linear law at any attitude (docs/recovery.md).
    #[arg(long)]
    pub no_recovery: bool,
    /// Attitude and altitude only: no position hold (docs/position.md).
    #[arg(long)]
    pub no_position_hold: bool,
    /// Closed-loop poles of the position loop (2 negative values, each horizontal axis).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "P1,P2"
    )]
    pub position_poles: Vec<f64>,
    /// Go to this position (world, m; z = 0 keeps the altitude) at `--goal-at`.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "X,Y,Z"
    )]
    pub goal: Vec<f64>,
    /// When the goal is given (s).
    #[arg(long, default_value_t = 0.0)]
    pub goal_at: f64,
    /// Land where it is at this time (s): descend at 0.3 m/s, motors at u_min on the ground.
    #[arg(long)]
    pub land_at: Option<f64>,
    /// No disturbance rejection: the loop without integral action (no
    /// disturbance observer, the fixed 0.15 rad tilt limit), as before
    /// issue 23 (docs/disturbance.md).
    #[arg(long)]
    pub no_integral: bool,
    /// Bandwidths (rad/s) of the disturbance observer: translation, tilt (default 6,10).
    #[arg(long, value_delimiter = ',', value_name = "L_XYZ,L_TILT")]
    pub rejection_bandwidth: Vec<f64>,
    #[command(flatten)]
    pub truth: TruthArgs,
    /// The stabilizer sees the state this late (s, whole steps).
    #[arg(long, default_value_t = 0.0)]
    pub state_delay: f64,
    /// The stabilizer runs every this many seconds, holding its command in
    /// between (whole steps; 0: every `--step`).
    #[arg(long, default_value_t = 0.0)]
    pub command_period: f64,
    /// `position_error_max` and `position_error_mean` from this time (s) to the end.
    #[arg(long, default_value_t = 0.0)]
    pub stats_from: f64,
    /// One of `plant_node sweep`'s standard disturbances, as the sweep flies
    /// it (docs/sweep.md): pitch+1deg, pitch-1deg, roll+1deg, roll-1deg,
    /// torque-impulse, force-step, or an upset (upside-down, on-side,
    /// pitch80-tumbling: from 50 m). Added to the --dtheta0 … offsets.
    #[arg(long, value_name = "NAME")]
    pub disturbance: Option<String>,
    /// End the flight once it is lost, as the robustness map does
    /// (docs/uncertainty.md): at a touchdown that is not a landing, or when
    /// the position error passes R (m) after --stats-from.
    #[arg(long, value_name = "R")]
    pub stop_when_lost: Option<f64>,
    /// Predict the delayed state over --state-delay with the controller's
    /// model and the commands it sent (docs/disturbance.md).
    #[arg(long)]
    pub predict_delay: bool,
    /// Fly with the detector in the loop (docs/detection.md): the controller
    /// is told nothing, the allocator and stabilizer act on what the detector
    /// declares from noisy IMU samples (1 kHz), as `--detect` does over DDS.
    /// The detection flight is a hover at 3 m from rest: it takes the frame,
    /// --failed/--fail-at, --degraded/--stuck/--degraded-at, --duration and
    /// --seed; other flight options are refused.
    #[arg(long)]
    pub detect: bool,
    /// Seed of the sensor noise with --detect.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// How the plant differs from the vehicle the controller assumes
/// (docs/disturbance.md; defaults: no difference).
#[derive(Debug, Clone, Args, Default)]
pub struct TruthArgs {
    /// The plant's mass is this times the frame's.
    #[arg(long)]
    pub mass_scale: Option<f64>,
    /// The plant's I11, I22, I33 are these times the frame's.
    #[arg(long, value_delimiter = ',', value_name = "X,Y,Z")]
    pub inertia_scale: Vec<f64>,
    /// Each motor's thrust and moment are this times the model's (one value per motor).
    #[arg(long, value_delimiter = ',', value_name = "A,B,...")]
    pub thrust_scale: Vec<f64>,
    /// Every motor's moment coefficient k_M is this times the frame's.
    #[arg(long)]
    pub moment_scale: Option<f64>,
    /// The centre of mass is here from the geometric centre (m, body frame).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "X,Y,Z"
    )]
    pub cog_offset: Vec<f64>,
    /// Every drag coefficient is this times the frame's.
    #[arg(long)]
    pub drag_scale: Option<f64>,
}

impl TruthArgs {
    /// The model error asked for (validated when the plant is built).
    pub fn mismatch(&self) -> Result<Mismatch, ModelError> {
        let mut m = Mismatch::default();
        if let Some(v) = self.mass_scale {
            m.mass_scale = v;
        }
        m.inertia_scale = triple("inertia-scale", &self.inertia_scale, m.inertia_scale)?;
        m.thrust_scale = self.thrust_scale.clone();
        if let Some(v) = self.moment_scale {
            m.moment_scale = v;
        }
        m.cog_offset = triple("cog-offset", &self.cog_offset, m.cog_offset)?;
        if let Some(v) = self.drag_scale {
            m.drag_scale = v;
        }
        Ok(m)
    }
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum TurbulenceArg {
    Light,
    Moderate,
    Severe,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SaturationArg {
    /// Keep thrust, pitch, roll before yaw.
    Prioritized,
    /// Clamp each motor.
    Clamp,
}

/// Three finite components `x,y,z` of the argument `name`, or `default` when not given.
fn triple(name: &str, v: &[f64], default: [f64; 3]) -> Result<[f64; 3], ModelError> {
    match v {
        [] => Ok(default),
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        [_, _, _] => Err(ModelError::InvalidParameter {
            name: name.into(),
            reason: format!("components must be finite, got {v:?}"),
        }),
        other => Err(ModelError::InvalidParameter {
            name: name.into(),
            reason: format!("give 3 components, got {}", other.len()),
        }),
    }
}

/// `plant_node simulate`: the whole loop in one process.
pub fn simulate(
    frame: &FrameArgs,
    flight: &FlightArgs,
    gain: &GainArgs,
    sim: &SimulateArgs,
) -> Result<Value, ModelError> {
    if sim.detect {
        return simulate_detect(frame, sim);
    }
    let f = frame.frame()?;
    let faults = frame.fault_set(&f)?;
    let mut sc = Scenario::new(f, faults);
    sc.fail_at = sim.fail_at;
    let pairs = |name: &str, v: &Option<String>| match v {
        Some(t) => multirotor_model::partial::parse_pairs(name, t),
        None => Ok(Vec::new()),
    };
    sc.partial = multirotor_model::PartialFaults::new(
        &sc.frame,
        &sc.fault_set,
        &pairs("degraded", &sim.degraded)?,
        &pairs("stuck", &sim.stuck)?,
    )?;
    if let Some(t) = sim.degraded_at {
        if !(t.is_finite() && t >= 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "degraded_at".into(),
                reason: format!("must be a finite time ≥ 0, got {t}"),
            });
        }
        if sc.partial.is_empty() {
            return Err(ModelError::InvalidParameter {
                name: "degraded_at".into(),
                reason: "given without --degraded or --stuck".into(),
            });
        }
    }
    sc.partial_at = sim.degraded_at;
    sc.failed_motor_time_constant = sim.failed_motor_time_constant;
    sc.assumed_failed_motor_time_constant = sim.assumed_failed_motor_time_constant;
    sc.esc_telemetry = sim.esc_telemetry;
    sc.flight_state = flight.flight_state();
    sc.duration = sim.duration;
    sc.step = sim.step;
    sc.initial_offset = [sim.dpsi0, sim.dtheta0, sim.dphi0];
    if sim.no_ground {
        sc.ground = None;
    }
    if sim.no_landing {
        sc.landing = None;
    }
    if sim.no_recovery {
        sc.recovery = None;
    }
    sc.wind = triple("wind", &sim.wind, [0.0; 3])?;
    sc.initial_position = triple(
        "initial-position",
        &sim.initial_position,
        sc.initial_position,
    )?;
    sc.initial_body_rates = triple("omega0", &sim.omega0, [0.0; 3])?;
    if let Some(d) = &sim.disturbance {
        d.parse::<multirotor_model::sweep::Disturbance>()?
            .apply(&mut sc);
    }
    for (name, v) in [
        ("dpsi0", sim.dpsi0),
        ("dtheta0", sim.dtheta0),
        ("dphi0", sim.dphi0),
    ] {
        if !v.is_finite() {
            return Err(ModelError::NotFinite {
                what: name,
                value: v,
            });
        }
    }
    sc.turbulence_seed = sim.turbulence_seed;
    for g in &sim.gust {
        let v: Vec<f64> = g
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| ModelError::InvalidParameter {
                name: "gust".into(),
                reason: format!("`{g}`: {e}"),
            })?;
        let [start, duration, x, y, z] = v[..] else {
            return Err(ModelError::InvalidParameter {
                name: "gust".into(),
                reason: format!("`{g}`: give T,DURATION,X,Y,Z (5 numbers), got {}", v.len()),
            });
        };
        let gust = multirotor_model::wind::Gust {
            start,
            duration,
            peak: [x, y, z],
        };
        gust.validate()?;
        sc.gusts.push(gust);
    }
    sc.turbulence = sim.turbulence.map(|t| match t {
        TurbulenceArg::Light => Turbulence::Light,
        TurbulenceArg::Moderate => Turbulence::Moderate,
        TurbulenceArg::Severe => Turbulence::Severe,
    });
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
    position_args(&mut sc, sim)?;
    if let Some(r) = sc.rejection.as_mut() {
        match sim.rejection_bandwidth.as_slice() {
            [] => {}
            [a, b] => (r.translation_bandwidth, r.tilt_bandwidth) = (*a, *b),
            other => {
                return Err(ModelError::InvalidParameter {
                    name: "rejection_bandwidth".into(),
                    reason: format!("needs 2 values, got {}", other.len()),
                })
            }
        }
        r.validate()?;
    }
    if sim.no_integral {
        sc.rejection = None;
    }
    sc.mismatch = sim.truth.mismatch()?;
    sc.mismatch.validate(&sc.frame)?;
    sc.state_delay = sim.state_delay;
    sc.command_period = sim.command_period;
    sc.stats_from = sim.stats_from;
    sc.predict_delay = sim.predict_delay;
    if let Some(r) = sim.stop_when_lost {
        if !(r.is_finite() && r > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "stop_when_lost".into(),
                reason: format!("must be positive, got {r}"),
            });
        }
        sc.stop_when_lost = Some(r);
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
    let mut min_altitude = f64::INFINITY;
    // the largest tilt is acos of the smallest B₃₃ (acos decreases): one acos at the end
    let mut min_vertical_cos: f64 = 1.0;
    let r = run(&sc, |smp| {
        min_altitude = min_altitude.min(smp.plant.state_vector()[8]);
        min_vertical_cos = min_vertical_cos.min(smp.plant.vertical_cos().clamp(-1.0, 1.0));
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
    let max_tilt = min_vertical_cos.acos();
    let s = r.final_state;
    Ok(json!({
        "final": {
            "t": r.t,
            "psi": s.x[0], "theta": s.x[1], "phi": s.x[2],
            "psi_dot": s.xdot[0], "theta_dot": s.xdot[1], "phi_dot": s.xdot[2],
            "position": s.r, "velocity": s.rdot,
            "rpm": r.rpm,
            "orientation": r.final_orientation,
            "body_rates": r.final_body_rates,
            "attitude_chart": match r.final_chart {
                AttitudeChart::Euler => "euler",
                AttitudeChart::Quaternion => "quaternion",
            },
            "tilt": r.final_tilt,
        },
        "min_altitude": min_altitude,
        // the largest tilt of body E3 from the vertical over the flight (rad)
        "max_tilt": max_tilt,
        "partial_faults": {
            "degraded": sc.partial.degraded().iter().map(|(m, e)| json!({"motor": m, "effectiveness": e})).collect::<Vec<_>>(),
            "stuck": sc.partial.stuck().iter().map(|(m, r)| json!({"motor": m, "rpm": r})).collect::<Vec<_>>(),
            "at": sc.partial_at,
            "failed_motor_time_constant": sc.failed_motor_time_constant,
            "assumed_failed_motor_time_constant": sc.assumed_failed_motor_time_constant,
        },
        "allocation_assumed": r.allocation.partial.label(),
        "fault_type": r.allocation.fault_type.label(),
        "feasible": r.allocation.fault_type != FaultType::Infeasible,
        "allocation_message": r.allocation.message,
        "stabilizer_error": r.stabilizer_error,
        "max_attitude_deviation": r.max_attitude_deviation,
        "max_altitude_deviation": r.max_altitude_deviation,
        "steps": r.steps,
        "saturated_steps": r.saturated_steps,
        "degraded_steps": r.degraded_steps,
        "psi_dot_equilibrium": r.allocation.psi_dot_equilibrium_or_zero(),
        "on_ground": r.on_ground,
        "impact_speed": r.touchdown.map(|t| t.impact_speed),
        "touchdown": r.touchdown.map(|t| json!({
            "t": t.time, "impact_speed": t.impact_speed,
            "horizontal_speed": t.horizontal_speed, "tilt": t.tilt,
        })),
        "cannot_hold": r.cannot_hold,
        "landing_started": r.landing_started,
        "recovery_steps": r.recovery_steps,
        // how the operating point was found (thesis_q, largest_margin,
        // tilt_margin) and its tilt margin (rad/s², 0: a direction out of reach)
        "method": r.allocation.method.map(|m| m.label()),
        "tilt_margin": r.allocation.tilt_margin,
        "position_hold": r.position_hold,
        "position_hold_error": r.position_hold_error,
        "hold_position": r.hold_position,
        "position_error": r.position_error,
        "position_error_max": r.position_error_max,
        "position_error_mean": r.position_error_mean,
        "stats_from": sim.stats_from,
        "integral": sc.rejection.is_some(),
        "predict_delay": sc.predict_delay,
        "landed": r.landed,
        "stopped": r.stopped.as_ref().map(|(t, why)| json!({"t": t, "why": why})),
        "refused_goals": r.refused_goals.iter().map(|(t, e)| json!({"t": t, "reason": e})).collect::<Vec<_>>(),
    }))
}

/// Position hold (on with `--stabilize` and altitude hold unless
/// `--no-position-hold`), its poles, the goal and the landing.
fn position_args(sc: &mut Scenario, sim: &SimulateArgs) -> Result<(), ModelError> {
    let invalid = |name: &str, reason: String| ModelError::InvalidParameter {
        name: name.into(),
        reason,
    };
    let mut p = PositionParams::default();
    match sim.position_poles.as_slice() {
        [] => {}
        [a, b] => p.poles = PolePair(*a, *b),
        other => {
            return Err(invalid(
                "position_poles",
                format!("needs 2 values, got {}", other.len()),
            ))
        }
    }
    p.validate()?;
    let on = sim.stabilize && !sim.no_altitude_hold && !sim.no_position_hold;
    if on {
        sc.position = Some(p);
    }
    let goal = match sim.goal.as_slice() {
        [] => None,
        [x, y, z] => Some([*x, *y, *z]),
        other => {
            return Err(invalid(
                "goal",
                format!("give 3 components x,y,z, got {}", other.len()),
            ))
        }
    };
    if (goal.is_some() || sim.land_at.is_some()) && !on {
        return Err(invalid(
            if goal.is_some() { "goal" } else { "land_at" },
            "needs position hold: --stabilize with altitude hold, without --no-position-hold"
                .into(),
        ));
    }
    for (name, t) in [("goal_at", Some(sim.goal_at)), ("land_at", sim.land_at)] {
        if let Some(t) = t {
            if !(t.is_finite() && t >= 0.0) {
                return Err(invalid(name, format!("must be finite and ≥ 0, got {t}")));
            }
        }
    }
    if let Some(g) = goal {
        sc.goals = vec![(sim.goal_at, g)];
    }
    sc.land_at = sim.land_at;
    Ok(())
}

/// The `plant_node` binary.
pub fn main() -> ExitCode {
    multirotor_cli::main::<Command>(crate::node::main)
}

/// `simulate --detect`: the detection flight of `multirotor_model::detect_flight`
/// with the faults of the command line; the JSON's `detection` holds what
/// was declared (motor, kind, estimate or speed, simulated time) and the
/// estimates every 10 ms.
fn simulate_detect(frame: &FrameArgs, sim: &SimulateArgs) -> Result<Value, ModelError> {
    use multirotor_model::detect::{DetectorConfig, Event};
    use multirotor_model::detect_flight::{
        fly_observed, EffectivenessDrop, Extras, MotorEvent, StuckMotor,
    };
    let f = frame.frame()?;
    let faults = frame.fault_set(&f)?;
    let pairs = |name: &str, v: &Option<String>| match v {
        Some(t) => multirotor_model::partial::parse_pairs(name, t),
        None => Ok(Vec::new()),
    };
    let degraded = pairs("degraded", &sim.degraded)?;
    let stuck = pairs("stuck", &sim.stuck)?;
    // validated as a fault set of this frame (refused with the reason)
    multirotor_model::PartialFaults::new(&f, &faults, &degraded, &stuck)?;
    if sim.stabilize || sim.wind.iter().any(|w| *w != 0.0) || sim.disturbance.is_some() {
        return Err(ModelError::InvalidParameter {
            name: "detect".into(),
            reason: "the detection flight has its own stabilizer and still air: give only the frame, the faults, --duration and --seed".into(),
        });
    }
    let h = 1e-3;
    let t_fail = sim.fail_at.unwrap_or(0.0);
    let t_partial = sim.degraded_at.unwrap_or(0.0);
    let events: Vec<MotorEvent> = faults
        .failed_motors()
        .iter()
        .map(|&m| MotorEvent {
            t: t_fail,
            motor: m,
            fails: true,
        })
        .collect();
    let extras = Extras {
        drops: degraded
            .iter()
            .map(|&(m, e)| EffectivenessDrop {
                t: t_partial,
                motor: m as u8,
                effectiveness: e,
            })
            .collect(),
        stuck: stuck
            .iter()
            .map(|&(m, r)| StuckMotor {
                t: t_partial,
                motor: m as u8,
                rpm: r,
            })
            .collect(),
        ..Extras::default()
    };
    let n = f.motors();
    let mut estimates: Vec<Value> = Vec::new();
    let mut k = 0usize;
    let run = fly_observed(
        &f,
        &events,
        DetectorConfig::default(),
        h,
        sim.duration,
        sim.seed,
        false,
        &extras,
        &mut |_, d, _, _| {
            if k.is_multiple_of(10) {
                let e = d.effectiveness();
                estimates.push(json!([
                    k as f64 * h,
                    (0..n).map(|j| e[j]).collect::<Vec<_>>()
                ]));
            }
            k += 1;
        },
    )?;
    let declared: Vec<Value> = run
        .declared
        .iter()
        .map(|(t, e)| match *e {
            Event::Failed(m) => json!({"motor": m, "kind": "failed", "t": t}),
            Event::Restored(m) => json!({"motor": m, "kind": "restored", "t": t}),
            Event::Degraded {
                motor,
                effectiveness,
            } => {
                json!({"motor": motor, "kind": "degraded", "effectiveness": effectiveness, "t": t})
            }
            Event::Stuck { motor, rpm } => {
                json!({"motor": motor, "kind": "stuck", "rpm": rpm, "t": t})
            }
        })
        .collect();
    Ok(json!({
        "detection": {
            "declared": declared,
            "estimates": estimates,
            "final_effectiveness": (0..n).map(|j| run.effectiveness[j]).collect::<Vec<_>>(),
            "final_confidence": (0..n).map(|j| run.effectiveness_confidence[j]).collect::<Vec<_>>(),
            "observable": run.observable,
            "true_effectiveness": (0..n).map(|j| run.true_effectiveness[j]).collect::<Vec<_>>(),
            "detected_motors": run.detected.failed_motors(),
            "false_alarms": run.false_alarms,
            "silent_events": run.silent_events,
        },
        "max_tilt": run.max_tilt,
        "max_altitude_loss": run.max_altitude_loss,
        "failed_motors": faults.failed_motors(),
    }))
}
