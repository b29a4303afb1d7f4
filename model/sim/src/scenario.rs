//! One closed loop in one process: allocation (Theorems 4–6) → feedback
//! (Theorems 7, 8) → plant (Theorems 1, 2), the same three library calls the
//! DDS nodes make, so offline studies and the live system cannot drift apart.

use serde::{Deserialize, Serialize};

use crate::chart::AttitudeChart;
use crate::disturbance::{wrench_at, TimedWrench};
use crate::integrate::{Ground, Plant, Touchdown};
use crate::mismatch::Mismatch;
use multirotor_control::feedback::{FeedbackLaw, Reference, Saturation};
use multirotor_control::landing::{LandingGuidance, LandingGuidanceParams};
use multirotor_control::position::{Mission, PositionLoop, PositionParams};
use multirotor_control::recovery::{Recovery, RecoveryConfig, RecoveryLaw, Upset};
use multirotor_control::rejection::{DisturbanceObserver, RejectionParams};
use multirotor_control::spin_down::SpinDown;
use multirotor_thesis::allocation::{Allocation, Allocator, FaultType, FlightState};
use multirotor_thesis::dynamics::{Dynamics, State, StateVector};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::{Frame, MotorVector};
use multirotor_thesis::gain::{design, Gain, GainDesign, PolePair, Poles};
use multirotor_thesis::linearize::{linearize, OperatingPoint};
use multirotor_thesis::partial::{self, PartialFaults};

/// How the stabilizer is set up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StabilizerConfig {
    pub design: GainDesign,
    /// Also hold altitude (the thrust row of (6.9)); off reproduces the thesis's 6-state loop.
    pub altitude_hold: bool,
    pub saturation: Saturation,
    /// Hold yaw instead of feeding it back when its authority is one-sided
    /// (e.g. hexa with motor 1 failed: hover forces u4 = 0).
    pub hold_one_sided_yaw: bool,
}

impl Default for StabilizerConfig {
    fn default() -> Self {
        StabilizerConfig {
            design: GainDesign::Poles(Poles::default_poles()),
            altitude_hold: true,
            saturation: Saturation::Prioritized,
            hold_one_sided_yaw: true,
        }
    }
}

impl StabilizerConfig {
    /// The thesis's chapter 6 loop: poles −300/−150, rotation only.
    pub fn thesis() -> Self {
        StabilizerConfig {
            design: GainDesign::Poles(Poles::thesis()),
            altitude_hold: false,
            saturation: Saturation::Prioritized,
            hold_one_sided_yaw: false,
        }
    }
}

/// What to do when the stabilizer cannot hold the operating point (a tilt
/// direction out of reach within the limits and no spin to take it back,
/// e.g. the hexa adjacent pairs, docs/physics.md): land where it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Landing {
    /// Descent speed (m/s) of the altitude reference.
    pub speed: f64,
    /// Pitch and roll poles while landing: slow and real, so that a tilt
    /// correction never overshoots into the side that cannot be taken back.
    pub tilt_poles: PolePair,
    /// Steer the horizontal velocity too ([`multirotor_control::landing`]):
    /// a velocity loop on a tilt axis in reach both ways, on a one-sided one
    /// the tilt rate that brings the velocity to 0 at touchdown. False: the
    /// altitude alone, as before.
    #[serde(default = "horizontal_default")]
    pub horizontal: bool,
}

fn horizontal_default() -> bool {
    true
}

impl Default for Landing {
    /// 0.3 m/s (touchdown ≤ 0.5 m/s); tilt poles −1, −0.5.
    fn default() -> Self {
        Landing {
            speed: 0.3,
            tilt_poles: PolePair(-1.0, -0.5),
            horizontal: true,
        }
    }
}

/// Can this law hold its operating point? Not when a tilt direction is out
/// of reach within the limits ([`FeedbackLaw::unreachable_tilt_directions`])
/// and the vehicle does not spin: a type II spin (at ψ̇* with drag, or the
/// thesis's accelerating one without) takes it back through the gyroscopic
/// coupling.
pub fn cannot_hold(law: &FeedbackLaw) -> bool {
    let spins = law.op.is_spinning() || law.yaw_acceleration_at_operating_point().abs() > 1e-6;
    !spins && !law.unreachable_tilt_directions().is_empty()
}

/// The law to land with when [`cannot_hold`]: the same design with the
/// landing's slow real tilt poles (pole placement designs only; None for LQR
/// or when it cannot be designed).
pub fn landing_law(
    dynamics: &Dynamics,
    allocation: &Allocation,
    cfg: &StabilizerConfig,
    landing: &Landing,
) -> Option<FeedbackLaw> {
    let GainDesign::Poles(mut p) = cfg.design else {
        return None;
    };
    p.pitch = landing.tilt_poles;
    p.roll = landing.tilt_poles;
    let slow = StabilizerConfig {
        design: GainDesign::Poles(p),
        ..*cfg
    };
    stabilizer_for(dynamics, allocation, &slow).ok()
}

/// The altitude reference of a landing that began at `t0` from `z0`:
/// descending at `speed` to 0.2 m below the ground (so that it touches down),
/// `(r3_ref, ṙ3_ref)` at time `t`.
pub fn landing_reference(landing: &Landing, t0: f64, z0: f64, t: f64) -> (f64, f64) {
    let r3 = (z0 - landing.speed * (t - t0)).max(-0.2);
    (r3, if r3 > -0.2 { -landing.speed } else { 0.0 })
}

/// A stabilizer for one allocation: linearize, check, design K.
pub fn stabilizer_for(
    dynamics: &Dynamics,
    allocation: &Allocation,
    cfg: &StabilizerConfig,
) -> Result<FeedbackLaw, ModelError> {
    let op = OperatingPoint::from_allocation(allocation)
        .ok_or_else(|| ModelError::Infeasible(allocation.message.clone()))?;
    let rows = allocation
        .rows
        .ok_or_else(|| ModelError::Infeasible(allocation.message.clone()))?;
    let mut lin = linearize(dynamics, &op)?;
    // a stuck motor sits at its speed in the operating point; the gain cannot move it
    lin.remaining
        .retain(|&j| allocation.partial.stuck_u(j).is_none());
    let gain: Gain = design(&lin, rows, &cfg.design, cfg.altitude_hold)?;
    let p = dynamics.frame().params();
    Ok(FeedbackLaw::new(
        &lin,
        gain,
        p.u_min,
        p.u_max,
        cfg.saturation,
        cfg.hold_one_sided_yaw,
    ))
}

/// A scenario: a frame, a fault set that strikes at `fail_at` (or from the start), a flight state.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub frame: Frame,
    pub fault_set: FaultSet,
    /// None: the motors are failed from t = 0, as in the thesis's runs.
    pub fail_at: Option<f64>,
    pub flight_state: FlightState,
    pub duration: f64,
    pub step: f64,
    /// δψ0, δθ0, δφ0 added to the operating point's attitude at t = 0.
    pub initial_offset: [f64; 3],
    pub initial_position: [f64; 3],
    /// Body rates Ω = (p, q, r) (rad/s) at t = 0 (an upset); the attitude is
    /// the operating point's plus `initial_offset`, any angles.
    pub initial_body_rates: [f64; 3],
    /// None: feed-forward alone, as chapter 5.
    pub stabilizer: Option<StabilizerConfig>,
    /// The ground at r3 = 0 (beyond the thesis); None: free space.
    pub ground: Option<Ground>,
    /// Constant wind (m/s, inertial); acts only through the frame's drag.
    pub wind: [f64; 3],
    /// Seed of Dryden turbulence about `wind` (None: steady wind).
    pub turbulence_seed: Option<u64>,
    /// Its intensity (MIL-HDBK-1797: W20 = 15, 30, 45 kt); None: W20 = the
    /// mean wind. Given without a seed, the seed is 0.
    pub turbulence: Option<crate::wind::Turbulence>,
    /// Discrete gusts on top of the wind ([`crate::wind::Gust`]).
    pub gusts: Vec<crate::wind::Gust>,
    /// Land when the stabilizer cannot hold ([`cannot_hold`]); None: keep
    /// trying, as the thesis's loop does.
    pub landing: Option<Landing>,
    /// Upset recovery outside the linear law's region ([`multirotor_control::recovery`]);
    /// None: Theorem 8's law everywhere.
    pub recovery: Option<RecoveryConfig>,
    /// Hold the position too ([`multirotor_control::position`], needs the stabilizer with
    /// altitude hold and a hover); None: attitude and altitude only.
    pub position: Option<PositionParams>,
    /// Goals (world, m) and when they are given (s): z > 0 the altitude, z = 0 keeps it.
    pub goals: Vec<(f64, [f64; 3])>,
    /// When to land where it is (s).
    pub land_at: Option<f64>,
    /// Wrenches on the `disturbance` path, in time (none by default).
    pub disturbances: Vec<TimedWrench>,
    /// Disturbance rejection ([`multirotor_control::rejection`]): the disturbance
    /// observer on translation and tilt, and the position loop's tilt limit
    /// from the operating point's margin. Only with altitude hold (the
    /// thesis's rotation-only loop stays as printed); None: the loop without
    /// integral action.
    pub rejection: Option<RejectionParams>,
    /// How the plant differs from the frame everything else assumes
    /// ([`crate::mismatch`]); the default is none.
    pub mismatch: Mismatch,
    /// The controller sees the state this late (s, whole steps); 0: at once.
    pub state_delay: f64,
    /// Partial faults of the plant ([`multirotor_thesis::partial`]), from
    /// `partial_at` (None: from the start); the allocator and the stabilizer
    /// are told them then, as they are told `fault_set` at `fail_at`.
    pub partial: PartialFaults,
    pub partial_at: Option<f64>,
    /// A failed motor spins down with this time constant
    /// ([`Plant::with_failed_motor_time_constant`]); 0: it stops at once.
    pub failed_motor_time_constant: f64,
    /// The spin-down time constant the controller assumes
    /// ([`multirotor_control::spin_down`]): it predicts the failed rotors'
    /// decay from what it last commanded them and compensates it. None: the
    /// plant's `failed_motor_time_constant` (the controller knows its
    /// rotors); Some(0): it assumes they stop at once.
    pub assumed_failed_motor_time_constant: Option<f64>,
    /// The controller reads the failed rotors' speeds from ESC telemetry (a
    /// measurement, as PX4's DShot telemetry) instead of predicting their
    /// decay: the spin-down compensation then needs no time constant.
    pub esc_telemetry: bool,
    /// The controller runs every `command_period` s and its command is held
    /// in between (whole steps); 0: every step.
    pub command_period: f64,
    /// `position_error_max` and `_mean` of the report from this time (s).
    pub stats_from: f64,
    /// End the flight once it is lost (the robustness map,
    /// [`crate::uncertainty`]): at a touchdown that is not a landing, or when
    /// the position error passes this distance (m) after `stats_from`.
    /// None: fly to the end.
    pub stop_when_lost: Option<f64>,
    /// A state predictor over the delay: the controller propagates the state
    /// it sees (`state_delay` late) to now with its own nominal model
    /// ((3.44)–(3.45), RK4 at `step`) and the commands it sent over that time
    /// (the motor lag and the wind it does not model), as a Smith predictor
    /// does (O. J. M. Smith, "Closer control of loops with dead time",
    /// Chemical Engineering Progress 53(5), 1957). Off: the delayed state.
    pub predict_delay: bool,
}

impl Scenario {
    /// The defaults of `plant_node simulate` (docs/interfaces.md): at rest at
    /// r = (0, 0, 3) m, step 0.1 ms.
    pub fn new(frame: Frame, fault_set: FaultSet) -> Self {
        Scenario {
            frame,
            fault_set,
            fail_at: None,
            flight_state: FlightState::hover(),
            duration: 1.0,
            step: 1e-4,
            initial_offset: [0.0; 3],
            initial_position: [0.0, 0.0, 3.0],
            initial_body_rates: [0.0; 3],
            stabilizer: None,
            ground: Some(Ground::default()),
            wind: [0.0; 3],
            turbulence_seed: None,
            turbulence: None,
            gusts: Vec::new(),
            landing: Some(Landing::default()),
            recovery: Some(RecoveryConfig::default()),
            position: None,
            goals: Vec::new(),
            land_at: None,
            disturbances: Vec::new(),
            rejection: Some(RejectionParams::default()),
            mismatch: Mismatch::default(),
            partial: PartialFaults::none(),
            partial_at: None,
            failed_motor_time_constant: 0.0,
            assumed_failed_motor_time_constant: None,
            esc_telemetry: false,
            state_delay: 0.0,
            command_period: 0.0,
            stats_from: 0.0,
            stop_when_lost: None,
            predict_delay: false,
        }
    }
}

/// One sample of a run, for recording and plotting.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    pub t: f64,
    pub plant: &'a Plant,
    /// The command sent for the step that follows.
    pub command: &'a MotorVector,
    pub saturated: bool,
    pub fault_active: bool,
    pub allocation: &'a Allocation,
    /// The recovery law flies this step ([`multirotor_control::recovery`]).
    pub recovering: bool,
}

/// What a run ends with.
#[derive(Debug, Clone)]
pub struct Report {
    pub final_state: State,
    /// The final attitude as the plant holds it (whichever chart): the
    /// quaternion (w, x, y, z), the body rates Ω (rad/s), the chart, and the
    /// tilt of the body E3 axis from the vertical (rad).
    pub final_orientation: [f64; 4],
    pub final_body_rates: [f64; 3],
    pub final_chart: AttitudeChart,
    pub final_tilt: f64,
    pub t: f64,
    pub rpm: Vec<f64>,
    /// Largest |δθ|, |δφ| (and |δψ| when yaw is controlled) from the operating point (rad).
    pub max_attitude_deviation: f64,
    /// Largest |r3 − (r3(0) + ½ c t²)| (m).
    pub max_altitude_deviation: f64,
    pub steps: usize,
    /// Steps where a motor limit shaped the command.
    pub saturated_steps: usize,
    /// Steps where, even redistributed, thrust, pitch or roll could not be delivered.
    pub degraded_steps: usize,
    pub allocation: Allocation,
    pub gain: Option<Gain>,
    /// Why the stabilizer could not be built for the current allocation, if so.
    pub stabilizer_error: Option<String>,
    /// The last touchdown on the ground, if any.
    pub touchdown: Option<Touchdown>,
    /// Resting on the ground at the end.
    pub on_ground: bool,
    /// The stabilizer could not hold the operating point ([`cannot_hold`]).
    pub cannot_hold: bool,
    /// When the landing began (s), if it did.
    pub landing_started: Option<f64>,
    /// Steps flown by the recovery law.
    pub recovery_steps: usize,
    /// The position loop flew at the end.
    pub position_hold: bool,
    /// Why it could not, if it was asked for.
    pub position_hold_error: Option<String>,
    /// Where it held at the end and the distance to it (m), with position hold.
    pub hold_position: Option<[f64; 3]>,
    pub position_error: Option<f64>,
    /// Largest and mean distance (m) from the held position from
    /// `stats_from` to the end (true state, every step), with position hold.
    pub position_error_max: Option<f64>,
    pub position_error_mean: Option<f64>,
    /// Landed by a `land_at` (on the ground, motors at u_min).
    pub landed: bool,
    /// When and why the flight ended early ([`Scenario::stop_when_lost`]).
    pub stopped: Option<(f64, String)>,
    /// Goals refused: (time, reason).
    pub refused_goals: Vec<(f64, String)>,
}

struct Controller {
    allocation: Allocation,
    law: Option<FeedbackLaw>,
    error: Option<String>,
    u_ff: MotorVector,
    cannot_hold: bool,
    recovery: Option<Recovery>,
    /// The position loop (None without position hold; the reason when it cannot fly).
    position: Option<Result<PositionLoop, String>>,
    /// The disturbance observer (with `rejection`, altitude hold and a law that holds).
    observer: Option<DisturbanceObserver>,
    /// The landing's horizontal guidance (a law that cannot hold, landing).
    guidance: Option<LandingGuidance>,
}

fn controller(
    frame: &Frame,
    faults: FaultSet,
    partial: &PartialFaults,
    sc: &Scenario,
    last_u: MotorVector,
) -> Result<Controller, ModelError> {
    let allocation = if partial.is_empty() {
        Allocator::new(frame.clone(), faults)?.solve(&sc.flight_state)?
    } else {
        partial::allocate(frame, faults, partial, &sc.flight_state, None)?
    };
    // an infeasible allocation keeps the last good feed-forward
    let u_ff = allocation.u.unwrap_or(last_u);
    let dynamics = partial::controller_dynamics(frame, faults, partial)?;
    let (mut law, error) = match &sc.stabilizer {
        Some(cfg) if allocation.is_feasible() => {
            match stabilizer_for(&dynamics, &allocation, cfg) {
                Ok(l) => (Some(l), None),
                Err(e) => (None, Some(e.to_string())),
            }
        }
        Some(_) => (None, Some(format!("no stabilizer: {}", allocation.message))),
        None => (None, None),
    };
    let hold = law.as_ref().is_some_and(cannot_hold);
    let mut guidance = None;
    if let (true, Some(landing), Some(cfg)) = (hold, &sc.landing, &sc.stabilizer) {
        if let Some(l) = landing_law(&dynamics, &allocation, cfg, landing) {
            if landing.horizontal {
                guidance = Some(LandingGuidance::for_law(
                    &l,
                    frame.params().g,
                    LandingGuidanceParams::default(),
                ));
            }
            law = Some(l);
        }
    }
    let recovery = match (&law, &sc.recovery) {
        (Some(l), Some(rc)) => Some(Recovery::new(RecoveryLaw::new(&dynamics, l, *rc))),
        _ => None,
    };
    // a vehicle that cannot hold lands: no position hold
    let position = match (&sc.position, &sc.stabilizer, &law) {
        (Some(_), Some(cfg), _) if !cfg.altitude_hold => {
            Some(Err("position hold needs altitude hold".to_string()))
        }
        (Some(_), Some(_), _) if sc.flight_state.c != 0.0 => Some(Err(format!(
            "position hold needs a hover (c = 0), got c = {}",
            sc.flight_state.c
        ))),
        (Some(_), Some(_), Some(_)) if hold => Some(Err(
            "cannot hold the operating point: landing, no position hold".to_string(),
        )),
        (Some(p), Some(_), Some(l)) => Some(
            PositionLoop::for_law(&dynamics, l, *p, sc.rejection.as_ref())
                .map_err(|e| e.to_string()),
        ),
        (Some(_), _, _) => Some(Err("position hold needs the stabilizer's law".to_string())),
        (None, _, _) => None,
    };
    let observer = match (&sc.rejection, &sc.stabilizer, &law) {
        (Some(r), Some(cfg), Some(_)) if cfg.altitude_hold && !hold => {
            Some(DisturbanceObserver::new(*r, dynamics.clone()))
        }
        _ => None,
    };
    Ok(Controller {
        guidance,
        allocation,
        law,
        error,
        u_ff,
        cannot_hold: hold,
        recovery,
        position,
        observer,
    })
}

/// Most RK4 steps a [`run`] takes (hours of computing); more is refused.
pub const MAX_STEPS: f64 = 1e10;

/// Run a scenario, calling `observe` before every step and after the last.
pub fn run(sc: &Scenario, mut observe: impl FnMut(&Sample)) -> Result<Report, ModelError> {
    if !(sc.duration.is_finite() && sc.duration >= 0.0) {
        return Err(ModelError::InvalidParameter {
            name: "duration".into(),
            reason: format!("must be finite and ≥ 0, got {}", sc.duration),
        });
    }
    if !(sc.step.is_finite() && sc.step > 0.0) {
        return Err(ModelError::InvalidParameter {
            name: "step".into(),
            reason: format!("must be positive, got {}", sc.step),
        });
    }
    // a step so small that the count of steps overflows would never end
    let steps = sc.duration / sc.step;
    if !(steps.is_finite() && steps <= MAX_STEPS) {
        return Err(ModelError::InvalidParameter {
            name: "step".into(),
            reason: format!(
                "{} s in steps of {} s is more than {MAX_STEPS:e} steps",
                sc.duration, sc.step
            ),
        });
    }
    for d in &sc.disturbances {
        d.validate()?;
    }
    let kind = sc.frame.kind();
    let mut faults_active = sc.fail_at.is_none() || sc.fail_at.is_some_and(|t| t <= 0.0);
    let initial_faults = if faults_active {
        sc.fault_set
    } else {
        FaultSet::none(kind)
    };
    let mut partial_active = sc.partial_at.is_none_or(|t| t <= 0.0);
    let none = PartialFaults::none();
    let known_partial = |active: bool| if active { &sc.partial } else { &none };
    let mut ctl = controller(
        &sc.frame,
        initial_faults,
        known_partial(partial_active),
        sc,
        MotorVector::zeros(),
    )?;
    let fs = sc.flight_state;
    let x0 = [
        sc.initial_offset[0],
        fs.theta + sc.initial_offset[1],
        fs.phi + sc.initial_offset[2],
    ];
    let state0 = State::at_rest(x0, sc.initial_position);
    // the plant's truth ([`Mismatch`]); the controller keeps `sc.frame`
    let dynamics0 = sc.mismatch.truth_dynamics(&sc.frame, initial_faults)?;
    let plant0 = if sc.initial_body_rates == [0.0; 3] {
        Plant::new(dynamics0, state0, ctl.u_ff)?
    } else {
        for v in sc.initial_body_rates {
            multirotor_thesis::error::finite("initial body rates", v)?;
        }
        Plant::from_body(
            dynamics0,
            multirotor_thesis::kinematics::attitude_quaternion(&x0),
            sc.initial_body_rates,
            sc.initial_position,
            [0.0; 3],
            ctl.u_ff,
        )?
    };
    let mut plant = plant0
        .with_ground(sc.ground)?
        .with_failed_motor_time_constant(sc.failed_motor_time_constant)?;
    if partial_active {
        plant.set_partial_faults(sc.partial.clone())?;
    }
    match (sc.turbulence_seed, sc.turbulence) {
        (None, None) => plant.set_wind(sc.wind)?,
        (seed, t) => plant.set_turbulent_wind_of(sc.wind, t, seed.unwrap_or(0))?,
    }
    for g in &sc.gusts {
        plant.add_gust(*g)?;
    }
    let steps = (sc.duration / sc.step).round() as usize;
    let r3_0 = sc.initial_position[2];
    let mut max_att: f64 = 0.0;
    let mut max_alt: f64 = 0.0;
    let mut saturated_steps = 0;
    let mut degraded_steps = 0;
    let mut recovery_steps = 0;
    let yaw_counts = |a: &Allocation| a.fault_type == FaultType::TypeI;
    let mut cannot = ctl.cannot_hold;
    // (start time, start altitude) of a landing
    let mut landing: Option<(f64, f64)> = None;
    if let Some(p) = &sc.position {
        p.validate()?;
    }
    let mut mission = sc
        .position
        .map(|p| Mission::new(p, sc.initial_position, 0.0));
    let mut goals = sc.goals.clone();
    goals.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut next_goal = 0;
    let mut land_pending = sc.land_at;
    let mut refused_goals = Vec::new();
    // the state the controller sees (state_delay late) and when it runs
    let whole_steps = |name: &str, v: f64| -> Result<usize, ModelError> {
        if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
            return Err(ModelError::InvalidParameter {
                name: name.into(),
                reason: format!("must be finite and in [0, 10] s, got {v}"),
            });
        }
        Ok((v / sc.step).round() as usize)
    };
    let delay_steps = whole_steps("state_delay", sc.state_delay)?;
    let command_every = whole_steps("command_period", sc.command_period)?.max(1);
    if !(sc.stats_from.is_finite() && sc.stats_from >= 0.0) {
        return Err(ModelError::InvalidParameter {
            name: "stats_from".into(),
            reason: format!("must be finite and ≥ 0, got {}", sc.stats_from),
        });
    }
    // the upset (rotation, body rates) only for a recovery law, which alone reads it
    let mut seen: std::collections::VecDeque<(f64, StateVector, Option<Upset>, bool)> =
        std::collections::VecDeque::with_capacity(delay_steps + 1);
    let mut held: Option<(multirotor_control::feedback::Command, bool)> = None;
    let mut r3_ref = r3_0;
    let mut mission_landing = false;
    let (mut err_max, mut err_sum, mut err_n) = (0.0f64, 0.0f64, 0usize);
    let mut stopped: Option<(f64, String)> = None;
    // the commands sent over the last `delay_steps` steps, and the model
    // the predictor propagates with (the controller's, not the plant's truth)
    let mut sent: std::collections::VecDeque<MotorVector> =
        std::collections::VecDeque::with_capacity(delay_steps + 1);
    let model = Dynamics::new(sc.frame.clone(), sc.fault_set)?;
    let mut steps_flown = steps;
    // the failed rotors still turning down, as the controller predicts them
    let mut spin_down: Option<SpinDown> = None;
    // the motors' measured speeds (ESC telemetry) now and one command before
    let mut telemetry = (*plant.motor_u(), *plant.motor_u(), 0.0);
    for n in 0..=steps {
        let t = n as f64 * sc.step;
        let fails_now = !faults_active && sc.fail_at.is_some_and(|tf| t >= tf);
        let degrades_now = !partial_active && sc.partial_at.is_some_and(|tp| t >= tp);
        if fails_now || degrades_now {
            faults_active |= fails_now;
            partial_active |= degrades_now;
            let faults = if faults_active {
                sc.fault_set
            } else {
                FaultSet::none(kind)
            };
            // validated against the whole fault set, so against any part of it
            let partial = known_partial(partial_active);
            // the rotors that fail now turn down from what they were last commanded
            let newly: Vec<usize> = faults
                .failed_motors()
                .iter()
                .map(|&m| m as usize - 1)
                .filter(|&j| !plant.fault_set().is_failed(j))
                .collect();
            let last_u = held.map_or(ctl.u_ff, |(c, _)| c.u);
            // with telemetry any positive constant: only the measured speeds are used
            let assumed = match (sc.esc_telemetry, sc.assumed_failed_motor_time_constant) {
                (true, _) => 1.0,
                (false, a) => a.unwrap_or(sc.failed_motor_time_constant),
            };
            spin_down = SpinDown::new(&sc.frame, assumed, t, &last_u, &newly)?.or(spin_down);
            plant.set_fault_set(faults)?;
            plant.set_partial_faults(partial.clone())?;
            ctl = controller(&sc.frame, faults, partial, sc, ctl.u_ff)?;
            cannot |= ctl.cannot_hold;
            held = None;
        }
        if ctl.cannot_hold && landing.is_none() && sc.landing.is_some() {
            landing = Some((t, plant.state_vector()[8]));
        }
        let s = *plant.state_vector();
        let upset = sc.recovery.is_some().then(|| plant.upset());
        let now = (t, s, upset, plant.on_ground());
        if delay_steps > 0 {
            seen.push_back(now);
            while seen.len() > delay_steps + 1 {
                seen.pop_front();
            }
        }
        let due = n % command_every == 0 || held.is_none();
        if due && sc.esc_telemetry {
            telemetry = (*plant.motor_u(), telemetry.0, t - telemetry.2);
            telemetry.2 = t;
        }
        // the spin-down compensation of a reference at the state the controller sees
        let spin = |r: Reference, t_m: f64, s_m: &StateVector| match spin_down.as_ref() {
            None => r,
            Some(sd) if sc.esc_telemetry => sd.compensate_measured(
                s_m,
                &telemetry.0,
                &telemetry.1,
                sc.step * command_every as f64,
                r,
            ),
            Some(sd) => sd.compensate(t_m, s_m, r),
        };
        if due {
            // what the controller sees
            let seen_now = if delay_steps > 0 { &seen[0] } else { &now };
            let (mut t_m, mut s_m, ground_m) = (seen_now.0, seen_now.1, seen_now.3);
            let upset_m = &seen_now.2;
            // the observer follows what is measured; the law flies the prediction
            let (t_seen, s_seen) = (t_m, s_m);
            r3_ref = r3_0 + 0.5 * fs.c * t * t;
            let mut r3dot_ref = fs.c * t;
            if let (Some((t0, z0)), Some(l)) = (landing, &sc.landing) {
                (r3_ref, r3dot_ref) = landing_reference(l, t0, z0, t);
            }
            if let Some(o) = ctl.observer.as_mut() {
                o.observe(t_seen, &s_seen);
            }
            if sc.predict_delay && delay_steps > 0 && !ground_m {
                // the model's accelerations and what the observer estimates
                // it misses, over the commands sent since the state seen
                let (d_v, d_tilt) = ctl
                    .observer
                    .as_ref()
                    .map_or(([0.0; 3], [0.0; 2]), |o| (o.translation(), o.tilt()));
                for u in sent.iter() {
                    let m = model.motor_output(&model.motor_inputs(u));
                    s_m = crate::integrate::rk4_step(&s_m, sc.step, |_, x| {
                        let mut d =
                            model.rhs_of(x, &m, &multirotor_thesis::dynamics::Wrench::default());
                        d[4] += d_tilt[0];
                        d[5] += d_tilt[1];
                        for k in 0..3 {
                            d[9 + k] += d_v[k];
                        }
                        d
                    });
                }
                t_m = t;
            }
            // goals, landing and take-off
            let pos = [s_m[6], s_m[7], s_m[8]];
            let mut position_ref = None;
            let mut mission_landed = false;
            if let Some(m) = mission.as_mut() {
                while next_goal < goals.len() && goals[next_goal].0 <= t {
                    let done = match &ctl.position {
                        Some(Ok(pl)) => m.goal(t, pos, goals[next_goal].1, &pl.move_limits()),
                        Some(Err(e)) => Err(format!("no position hold: {e}")),
                        None => Err("no position hold".into()),
                    };
                    if let Err(e) = done {
                        refused_goals.push((t, e));
                    }
                    next_goal += 1;
                }
                if land_pending.is_some_and(|tl| tl <= t) {
                    m.land(t, pos);
                    land_pending = None;
                }
                m.update(ground_m);
                if let (Some(Ok(pl)), None) = (&ctl.position, landing) {
                    let sp = m.setpoint(t);
                    (r3_ref, r3dot_ref) = (sp.p[2], sp.v[2]);
                    position_ref = Some(match ctl.observer.as_mut() {
                        Some(o) => o.position_reference(pl, t_m, &s_m, &sp, ground_m),
                        None => pl.reference(&s_m, &sp, ground_m),
                    });
                }
                mission_landed = position_ref.is_some() && m.landed();
                // a landing begins: the observer starts again
                if m.landing() != mission_landing {
                    mission_landing = m.landing();
                    if let Some(o) = ctl.observer.as_mut() {
                        o.reset();
                    }
                }
            }
            let mut recovering = false;
            let cmd = match ctl.law.as_mut() {
                // landed: motors off
                _ if (landing.is_some() && ground_m) || mission_landed => {
                    multirotor_control::feedback::Command {
                        u: MotorVector::zeros(),
                        saturated: false,
                        degraded: false,
                    }
                }
                Some(law) => {
                    let rec = ctl
                        .recovery
                        .as_mut()
                        .zip(upset_m.as_ref())
                        .and_then(|(r, up)| r.command(t_m, up, law, r3_ref, r3dot_ref).0);
                    recovering = rec.is_some();
                    let observer = ctl.observer.as_mut().filter(|_| !recovering && !ground_m);
                    match (rec, observer) {
                        (Some(c), _) => c,
                        (None, Some(o)) => {
                            let r = position_ref
                                .unwrap_or_else(|| Reference::altitude(r3_ref, r3dot_ref));
                            let r = spin(o.compensate(law, &s_m, r), t_m, &s_m);
                            let c = law.command_to(&s_m, &r);
                            o.sent(&s_m, &c.u);
                            if let Some(sd) = spin_down.as_ref().filter(|sd| sd.active(t_m)) {
                                let (rot, tra) = if sc.esc_telemetry {
                                    sd.accelerations_of(&telemetry.0, &s_m)
                                } else {
                                    sd.accelerations(t_m, &s_m)
                                };
                                o.add_known(tra, [rot[1], rot[2]]);
                            }
                            c
                        }
                        // position hold gives the linear law its reference
                        (None, None) => {
                            let mut r = position_ref
                                .unwrap_or_else(|| Reference::altitude(r3_ref, r3dot_ref));
                            // not while failed rotors turning down still matter: the
                            // motors opposing them are off their limits, the law two-sided
                            let spinning = spin_down.as_ref().is_some_and(|sd| {
                                sd.significant(t_m, sc.esc_telemetry.then_some(&telemetry.0))
                            });
                            if let (Some(gd), Some(_), Some(l), false) =
                                (ctl.guidance.as_ref(), landing, &sc.landing, spinning)
                            {
                                r = gd.reference(&s_m, s_m[8].max(0.0) / l.speed, r);
                            }
                            law.command_to(&s_m, &spin(r, t_m, &s_m))
                        }
                    }
                }
                None => multirotor_control::feedback::Command {
                    u: ctl.u_ff,
                    saturated: false,
                    degraded: false,
                },
            };
            // recovery flying or on the ground: the observer starts again after
            if recovering || ground_m || mission_landed {
                if let Some(o) = ctl.observer.as_mut() {
                    o.reset();
                }
            }
            held = Some((cmd, recovering));
        }
        let Some((cmd, recovering)) = held else {
            unreachable!("a command is computed when none is held")
        };
        let mut dev = (s[1] - fs.theta).abs().max((s[2] - fs.phi).abs());
        if yaw_counts(&ctl.allocation) {
            dev = dev.max(multirotor_thesis::linearize::wrap_angle(s[0]).abs());
        }
        max_att = max_att.max(dev);
        max_alt = max_alt.max((s[8] - r3_ref).abs());
        if let (Some(m), Some(Ok(_)), None) = (&mission, &ctl.position, landing) {
            if t >= sc.stats_from - 0.5 * sc.step {
                let e = m.distance_to_go([s[6], s[7], s[8]]);
                err_max = err_max.max(e);
                err_sum += e;
                err_n += 1;
                if sc.stop_when_lost.is_some_and(|r| e > r) {
                    stopped = Some((t, format!("{e:.3} m from the held position")));
                }
            }
        }
        if sc.stop_when_lost.is_some()
            && plant.touchdowns() > 0
            && landing.is_none()
            && !mission_landing
        {
            stopped = Some((t, "touched the ground".into()));
        }
        observe(&Sample {
            t,
            plant: &plant,
            command: &cmd.u,
            saturated: cmd.saturated,
            fault_active: faults_active,
            allocation: &ctl.allocation,
            recovering,
        });
        if n == steps {
            break;
        }
        if stopped.is_some() {
            steps_flown = n;
            break;
        }
        if cmd.saturated {
            saturated_steps += 1;
        }
        if cmd.degraded {
            degraded_steps += 1;
        }
        if recovering {
            recovery_steps += 1;
        }
        if !sc.disturbances.is_empty() {
            plant.set_wrench(wrench_at(&sc.disturbances, t, &s))?;
        }
        plant.step(sc.step, &cmd.u)?;
        if sc.predict_delay {
            sent.push_back(cmd.u);
            while sent.len() > delay_steps {
                sent.pop_front();
            }
        }
    }
    let end = plant.state_vector();
    let position_hold = landing.is_none() && matches!(ctl.position, Some(Ok(_)));
    Ok(Report {
        position_hold,
        position_hold_error: match &ctl.position {
            Some(Err(e)) => Some(e.clone()),
            _ => None,
        },
        hold_position: mission
            .as_ref()
            .filter(|_| position_hold)
            .map(Mission::hold_position),
        position_error: mission
            .as_ref()
            .filter(|_| position_hold)
            .map(|m| m.distance_to_go([end[6], end[7], end[8]])),
        position_error_max: (position_hold && err_n > 0).then_some(err_max),
        position_error_mean: (position_hold && err_n > 0).then(|| err_sum / err_n as f64),
        landed: position_hold && mission.as_ref().is_some_and(Mission::landed),
        stopped,
        refused_goals,
        final_state: plant.state(),
        final_orientation: plant.orientation(),
        final_body_rates: plant.body_rates(),
        final_chart: plant.attitude_chart(),
        final_tilt: crate::chart::tilt_of(&plant.rotation()),
        t: plant.time(),
        rpm: plant.motor_rpm(),
        max_attitude_deviation: max_att,
        max_altitude_deviation: max_alt,
        steps: steps_flown,
        saturated_steps,
        degraded_steps,
        gain: ctl.law.as_ref().map(|l| l.gain.clone()),
        allocation: ctl.allocation,
        stabilizer_error: ctl.error,
        touchdown: plant.last_touchdown(),
        on_ground: plant.on_ground(),
        cannot_hold: cannot,
        landing_started: landing.map(|(t, _)| t),
        recovery_steps,
    })
}
