//! The fault-tolerance map: every fault set of a frame flown for a fixed
//! time from a set of standard disturbances, each flight through the same
//! closed loop as `plant_node simulate` ([`crate::scenario::run`]), measured
//! into one [`Row`]. The parallel driver, the files and the figure are
//! `plant_node sweep` (docs/sweep.md); this module is the one flight and
//! its measures, and the deterministic list of flights that shards split.

use serde::{Deserialize, Serialize};

use crate::disturbance::TimedWrench;
use crate::scenario::{cannot_hold, run, stabilizer_for, Report, Scenario, StabilizerConfig};
use multirotor_thesis::allocation::{FaultType, FlightState, Method};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::Frame;
use multirotor_thesis::partial::PartialFaults;

/// 1° in radians: the standard tilt disturbance.
pub const ONE_DEGREE: f64 = std::f64::consts::PI / 180.0;

/// The standard disturbances every fault set is flown from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Disturbance {
    /// Start pitched by +1° (δθ0).
    #[serde(rename = "pitch+1deg")]
    PitchUp,
    /// Start pitched by −1°.
    #[serde(rename = "pitch-1deg")]
    PitchDown,
    /// Start rolled by +1° (δφ0).
    #[serde(rename = "roll+1deg")]
    RollUp,
    /// Start rolled by −1°.
    #[serde(rename = "roll-1deg")]
    RollDown,
    /// A body torque of [`IMPULSE_TORQUE`] about the body diagonal E1 + E2 for
    /// [`IMPULSE_DURATION`] from t = 0.5 s: an angular impulse of 0.01 N m s,
    /// what a `disturbance` message `{torque: {x: 0.354, y: 0.354}}` with
    /// `disturbance_duration:=0.02` gives.
    #[serde(rename = "torque-impulse")]
    TorqueImpulse,
    /// A wind-like push: [`FORCE_STEP`] along world E1 from t = 1 s to the end,
    /// fixed in the world (re-expressed in the body at every step), on the
    /// `disturbance` path.
    #[serde(rename = "force-step")]
    ForceStep,
    /// Upset (docs/recovery.md): upside down (φ0 = π) from [`UPSET_ALTITUDE`].
    #[serde(rename = "upside-down")]
    UpsideDown,
    /// Upset: on the side (φ0 = π/2) turning at 3 rad/s about body E3.
    #[serde(rename = "on-side")]
    OnSide,
    /// Upset: pitched 80° with body rates (2, −3, 1) rad/s.
    #[serde(rename = "pitch80-tumbling")]
    Pitch80Tumbling,
}

/// Where the upset flights start (m): high enough for the recovery's
/// altitude loss (≤ 1.2 m over the grid of docs/recovery.md) and more.
pub const UPSET_ALTITUDE: f64 = 50.0;

/// Magnitude of the torque impulse (N m).
pub const IMPULSE_TORQUE: f64 = 0.5;
/// Duration of the torque impulse (s).
pub const IMPULSE_DURATION: f64 = 0.02;
/// Magnitude of the force step (N).
pub const FORCE_STEP: f64 = 1.0;

impl Disturbance {
    /// The standard set, in the order of the map's rows.
    pub const ALL: [Disturbance; 6] = [
        Disturbance::PitchUp,
        Disturbance::PitchDown,
        Disturbance::RollUp,
        Disturbance::RollDown,
        Disturbance::TorqueImpulse,
        Disturbance::ForceStep,
    ];

    /// The upset set (`--disturbance upset`), beside the standard six.
    pub const UPSET: [Disturbance; 3] = [
        Disturbance::UpsideDown,
        Disturbance::OnSide,
        Disturbance::Pitch80Tumbling,
    ];

    /// Every disturbance, in the order of the map's rows.
    pub fn every() -> impl Iterator<Item = Disturbance> {
        Self::ALL.into_iter().chain(Self::UPSET)
    }

    /// The name on the command line and in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            Disturbance::PitchUp => "pitch+1deg",
            Disturbance::PitchDown => "pitch-1deg",
            Disturbance::RollUp => "roll+1deg",
            Disturbance::RollDown => "roll-1deg",
            Disturbance::TorqueImpulse => "torque-impulse",
            Disturbance::ForceStep => "force-step",
            Disturbance::UpsideDown => "upside-down",
            Disturbance::OnSide => "on-side",
            Disturbance::Pitch80Tumbling => "pitch80-tumbling",
        }
    }

    /// Put this disturbance into a scenario.
    pub fn apply(self, sc: &mut Scenario) {
        let torque = IMPULSE_TORQUE * std::f64::consts::FRAC_1_SQRT_2;
        match self {
            Disturbance::PitchUp => sc.initial_offset[1] += ONE_DEGREE,
            Disturbance::PitchDown => sc.initial_offset[1] -= ONE_DEGREE,
            Disturbance::RollUp => sc.initial_offset[2] += ONE_DEGREE,
            Disturbance::RollDown => sc.initial_offset[2] -= ONE_DEGREE,
            Disturbance::TorqueImpulse => sc.disturbances.push(TimedWrench {
                start: 0.5,
                duration: Some(IMPULSE_DURATION),
                force: [0.0; 3],
                torque: [torque, torque, 0.0],
                force_in_world: false,
            }),
            Disturbance::ForceStep => sc.disturbances.push(TimedWrench {
                start: 1.0,
                duration: None,
                force: [FORCE_STEP, 0.0, 0.0],
                torque: [0.0; 3],
                force_in_world: true,
            }),
            Disturbance::UpsideDown => {
                sc.initial_position[2] = UPSET_ALTITUDE;
                sc.initial_offset[2] += std::f64::consts::PI;
            }
            Disturbance::OnSide => {
                sc.initial_position[2] = UPSET_ALTITUDE;
                sc.initial_offset[2] += std::f64::consts::FRAC_PI_2;
                sc.initial_body_rates = [0.0, 0.0, 3.0];
            }
            Disturbance::Pitch80Tumbling => {
                sc.initial_position[2] = UPSET_ALTITUDE;
                sc.initial_offset[1] += 80.0 * ONE_DEGREE;
                sc.initial_body_rates = [2.0, -3.0, 1.0];
            }
        }
    }
}

impl std::fmt::Display for Disturbance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Disturbance {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, ModelError> {
        Disturbance::every()
            .find(|d| d.name() == s.trim())
            .ok_or_else(|| ModelError::InvalidParameter {
                name: "disturbance".into(),
                reason: format!(
                    "unknown disturbance '{s}' (expected one of {})",
                    Disturbance::every()
                        .map(|d| d.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }
}

/// How the fault set is flown, decided before the flight (the verdict of
/// docs/physics.md's fault table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// Held at a static operating point (type I, or type II without yaw torque).
    Hold,
    /// Held spinning at the steady yaw rate ψ̇* (type II with drag).
    Spin,
    /// A tilt direction is out of reach and nothing spins: lands where it is.
    Land,
    /// No realizable flight state: falls.
    Infeasible,
    /// Feasible, but no stabilizer could be designed.
    NoLaw,
}

impl Class {
    pub const ALL: [Class; 5] = [
        Class::Hold,
        Class::Spin,
        Class::Land,
        Class::Infeasible,
        Class::NoLaw,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Class::Hold => "hold",
            Class::Spin => "spin",
            Class::Land => "land",
            Class::Infeasible => "infeasible",
            Class::NoLaw => "no_law",
        }
    }
    /// What the flight should end as.
    pub fn expected(self) -> Outcome {
        match self {
            Class::Hold => Outcome::Held,
            Class::Spin => Outcome::HeldSpinning,
            Class::Land => Outcome::Landed,
            Class::Infeasible | Class::NoLaw => Outcome::Crashed,
        }
    }
}

/// What the flight did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// In the air throughout, the tilt settled for the last [`SETTLED_FOR`]
    /// within [`SETTLE_BAND`], below [`HELD_TILT`], the altitude within
    /// [`HELD_ALTITUDE`] of the start.
    Held,
    /// Held, at a spinning operating point.
    HeldSpinning,
    /// On the ground at the end, touched down at ≤ [`GENTLE_TOUCHDOWN`] with a
    /// tilt below [`HELD_TILT`].
    Landed,
    /// Still descending to land at the end.
    Landing,
    /// Touched down harder or more tilted than a landing.
    Crashed,
    /// In the air but not held (diverging, or not settled), or the
    /// integration stopped (θ at ±π/2).
    Lost,
}

impl Outcome {
    pub const ALL: [Outcome; 6] = [
        Outcome::Held,
        Outcome::HeldSpinning,
        Outcome::Landed,
        Outcome::Landing,
        Outcome::Crashed,
        Outcome::Lost,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Held => "held",
            Outcome::HeldSpinning => "held_spinning",
            Outcome::Landed => "landed",
            Outcome::Landing => "landing",
            Outcome::Crashed => "crashed",
            Outcome::Lost => "lost",
        }
    }
    pub fn is_held(self) -> bool {
        matches!(self, Outcome::Held | Outcome::HeldSpinning)
    }
}

/// The tilt band of the settling time (rad): 1 mrad about the final attitude.
pub const SETTLE_BAND: f64 = 1e-3;
/// How long before the end a held flight must have settled (s).
pub const SETTLED_FOR: f64 = 1.0;
/// Largest final tilt of a held flight (rad) and of a landing's touchdown.
pub const HELD_TILT: f64 = 0.1;
/// Largest final altitude error of a held flight (m).
pub const HELD_ALTITUDE: f64 = 0.1;
/// Largest vertical speed of a landing's touchdown (m/s).
pub const GENTLE_TOUCHDOWN: f64 = 0.5;
/// A held flight also holds its position within this distance of the start (m) …
pub const POSITION_HELD: f64 = 0.05;
/// … and moves slower than this at the end (m/s).
pub const POSITION_STILL: f64 = 0.005;

/// How every flight of a sweep is flown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepConfig {
    /// Flight time (s).
    pub duration: f64,
    /// RK4 step and control period (s).
    pub step: f64,
    /// Start altitude (m).
    pub altitude: f64,
    pub stabilizer: StabilizerConfig,
    /// Hold the position too (docs/position.md), as `simulate --stabilize`
    /// does. Off by default: the map's "held" asks the attitude to settle
    /// within 1 mrad, which a vehicle tilting to fly back does not (yet).
    pub position_hold: bool,
    /// Disturbance rejection ([`multirotor_control::rejection`], on as in `simulate`);
    /// false: the loop without integral action.
    pub integral: bool,
}

impl Default for SweepConfig {
    /// 10 s at 1 kHz from 2 m (a 0.3 m/s landing is down within the 10 s),
    /// the default stabilizer (docs/sweep.md).
    fn default() -> Self {
        SweepConfig {
            duration: 10.0,
            step: 1e-3,
            altitude: 2.0,
            stabilizer: StabilizerConfig::default(),
            position_hold: false,
            integral: true,
        }
    }
}

/// One flight of a sweep: where it is in the whole list, what it flies.
#[derive(Debug, Clone)]
pub struct Flight {
    /// Index in the whole sweep's list (shards keep it).
    pub index: usize,
    pub frame: Frame,
    pub fault_set: FaultSet,
    pub disturbance: Disturbance,
    /// Partial faults from the start, known to the controller
    /// ([`multirotor_thesis::partial`]; none in the map, the tolerance table's
    /// flights in [`crate::tolerance`]).
    pub partial: PartialFaults,
}

/// A frame and the fault sets to fly on it (None: the thesis's).
pub type FrameSets = (Frame, Option<Vec<FaultSet>>);

/// The whole sweep's list: for each frame, its fault sets (the thesis's,
/// [`FaultSet::all_in_thesis`], or `sets` when given), each with every
/// disturbance, in that order.
pub fn flights(frames: &[FrameSets], disturbances: &[Disturbance]) -> Vec<Flight> {
    let mut out = Vec::new();
    for (frame, sets) in frames {
        let sets = match sets {
            Some(s) => s.clone(),
            None => FaultSet::all_in_thesis(frame.kind()),
        };
        for f in sets {
            for &d in disturbances {
                out.push(Flight {
                    index: out.len(),
                    frame: frame.clone(),
                    fault_set: f,
                    disturbance: d,
                    partial: PartialFaults::none(),
                });
            }
        }
    }
    out
}

/// Shard `i` of `n` (0-based): every flight whose index ≡ i (mod n). The
/// shards partition the list, and round robin spreads the costly frames
/// (octo) evenly over them.
pub fn shard(flights: Vec<Flight>, i: usize, n: usize) -> Result<Vec<Flight>, ModelError> {
    if n == 0 || i >= n {
        return Err(ModelError::InvalidParameter {
            name: "shard".into(),
            reason: format!("need 0 ≤ I < N in I/N, got {i}/{n}"),
        });
    }
    Ok(flights.into_iter().filter(|f| f.index % n == i).collect())
}

/// One flight, measured: one line of the map's CSV.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Index in the whole sweep, and the whole sweep's number of flights
    /// (so that a merge can tell a missing shard).
    pub flight: usize,
    pub flights: usize,
    /// `hexa`, `hexa-ppnnpn` ([`Frame::label`]).
    pub frame: String,
    /// The motors' spin directions (PNPNPN …).
    pub spin_pattern: String,
    /// Failed motors, space separated (empty: none).
    pub failed: String,
    pub disturbance: Disturbance,
    /// Table 4.2: I, II or infeasible.
    pub fault_type: String,
    pub class: Class,
    /// Where the gain is designed: `thesis` (the Q rule, (5.1)–(5.2)),
    /// `margin` (the largest-margin input), empty when infeasible; spinning
    /// when `psi_dot_equilibrium` ≠ 0.
    pub operating_point: String,
    /// ψ̇* (rad/s), 0 when yaw is held or nothing spins.
    pub psi_dot_equilibrium: f64,
    pub outcome: Outcome,
    pub held: bool,
    /// Held, and within [`POSITION_HELD`] of the start, slower than [`POSITION_STILL`] at the end.
    pub position_held: bool,
    /// Largest tilt of body E3 from the vertical, acos(cos θ cos φ) (rad).
    pub peak_tilt: f64,
    pub final_tilt: f64,
    /// Horizontal distance from the start position (m): largest and at the end.
    pub peak_position_error: f64,
    pub final_position_error: f64,
    /// Horizontal speed at the end (m/s).
    pub final_speed: f64,
    /// Largest |r3 − r3_ref| (m), the landing's descending reference included.
    pub max_altitude_error: f64,
    /// Last time the attitude was more than [`SETTLE_BAND`] from its final
    /// value (s); empty unless held.
    pub settling_time: Option<f64>,
    /// When it touched the ground, and how fast (empty: it did not).
    pub time_to_land: Option<f64>,
    pub impact_speed: Option<f64>,
    /// Share of the steps where a motor limit shaped the command.
    pub saturated_share: f64,
    pub steps: usize,
    /// Why the stabilizer or the integration failed (empty: it did not).
    pub error: String,
}

impl Row {
    /// The fault set as the thesis writes it, `{1,2}`.
    pub fn fault_label(&self) -> String {
        format!(
            "{{{}}}",
            self.failed.split_whitespace().collect::<Vec<_>>().join(",")
        )
    }
}

/// The operating point's method, as the `operating_point` column writes it.
fn operating_point_label(m: Option<Method>) -> &'static str {
    match m {
        Some(Method::ThesisQ) => "thesis",
        Some(Method::LargestMargin) => "margin",
        Some(Method::TiltMargin) => "tilt_margin",
        Some(Method::General) => "general",
        None => "",
    }
}

/// The verdict of a report: how this fault set is flown.
pub fn class_of(r: &Report) -> Class {
    if r.allocation.fault_type == FaultType::Infeasible {
        Class::Infeasible
    } else if r.stabilizer_error.is_some() {
        Class::NoLaw
    } else if r.cannot_hold {
        Class::Land
    } else if r.allocation.psi_dot_equilibrium_or_zero() != 0.0 {
        Class::Spin
    } else {
        Class::Hold
    }
}

/// The verdict without flying (for a flight whose integration stopped, so
/// that there is no report): the same allocation and law [`run`] builds.
pub fn verdict(flight: &Flight, cfg: &SweepConfig) -> (FaultType, Class, Option<Method>, f64) {
    let a = multirotor_thesis::partial::allocate(
        &flight.frame,
        flight.fault_set,
        &flight.partial,
        &FlightState::hover(),
        None,
    );
    let Ok(a) = a else {
        return (FaultType::Infeasible, Class::NoLaw, None, 0.0);
    };
    if a.fault_type == FaultType::Infeasible {
        return (a.fault_type, Class::Infeasible, a.method, 0.0);
    }
    let law = multirotor_thesis::partial::controller_dynamics(
        &flight.frame,
        flight.fault_set,
        &flight.partial,
    )
    .and_then(|d| stabilizer_for(&d, &a, &cfg.stabilizer));
    let class = match law {
        Err(_) => Class::NoLaw,
        Ok(l) if cannot_hold(&l) => Class::Land,
        Ok(l) if l.op.is_spinning() => Class::Spin,
        Ok(_) => Class::Hold,
    };
    (
        a.fault_type,
        class,
        a.method,
        a.psi_dot_equilibrium_or_zero(),
    )
}

/// The scenario a flight flies (what `plant_node simulate --stabilize
/// --duration 10 --step 0.001` with the disturbance would).
pub fn scenario(flight: &Flight, cfg: &SweepConfig) -> Scenario {
    let mut sc = Scenario::new(flight.frame.clone(), flight.fault_set);
    sc.partial = flight.partial.clone();
    sc.duration = cfg.duration;
    sc.step = cfg.step;
    sc.initial_position = [0.0, 0.0, cfg.altitude];
    sc.stabilizer = Some(cfg.stabilizer);
    // as `simulate --stabilize`: position hold on (docs/position.md)
    if cfg.position_hold {
        sc.position = Some(multirotor_control::position::PositionParams::default());
    }
    if !cfg.integral {
        sc.rejection = None;
    }
    flight.disturbance.apply(&mut sc);
    sc
}

fn tilt(theta: f64, phi: f64) -> f64 {
    (theta.cos() * phi.cos()).clamp(-1.0, 1.0).acos()
}

/// Fly one flight and measure it. Never fails: an integration that stops
/// (θ at ±π/2) is the outcome [`Outcome::Lost`] with its reason.
pub fn fly(flight: &Flight, total: usize, cfg: &SweepConfig) -> Row {
    let sc = scenario(flight, cfg);
    let start = sc.initial_position;
    let steps = (cfg.duration / cfg.step).round() as usize;
    // (t, θ, φ) every step, for the settling time
    let mut attitude: Vec<(f64, f64, f64)> = Vec::with_capacity(steps + 1);
    let mut peak_tilt: f64 = 0.0;
    let mut peak_position: f64 = 0.0;
    let mut last_t = 0.0;
    let result = run(&sc, |s| {
        let x = s.plant.state_vector();
        attitude.push((s.t, x[1], x[2]));
        peak_tilt = peak_tilt.max(tilt(x[1], x[2]));
        peak_position = peak_position.max((x[6] - start[0]).hypot(x[7] - start[1]));
        last_t = s.t;
    });
    let frame = flight.frame.label();
    let spin_pattern = flight.frame.spin_pattern().to_string();
    let failed = flight
        .fault_set
        .failed_motors()
        .iter()
        .map(|m| m.to_string())
        .collect::<Vec<_>>()
        .join(" ");
    let r = match result {
        Ok(r) => r,
        Err(e) => {
            let (fault_type, class, method, psi_dot) = verdict(flight, cfg);
            return Row {
                flight: flight.index,
                flights: total,
                frame,
                spin_pattern,
                failed,
                disturbance: flight.disturbance,
                fault_type: fault_type.label().to_string(),
                class,
                operating_point: operating_point_label(method).to_string(),
                psi_dot_equilibrium: psi_dot,
                outcome: Outcome::Lost,
                held: false,
                position_held: false,
                peak_tilt,
                final_tilt: attitude.last().map_or(0.0, |a| tilt(a.1, a.2)),
                peak_position_error: peak_position,
                final_position_error: f64::NAN,
                final_speed: f64::NAN,
                max_altitude_error: f64::NAN,
                settling_time: None,
                time_to_land: None,
                impact_speed: None,
                saturated_share: 0.0,
                steps: attitude.len().saturating_sub(1),
                error: format!("t = {last_t:.3} s: {e}"),
            };
        }
    };
    let class = class_of(&r);
    let s = r.final_state;
    let final_tilt = tilt(s.x[1], s.x[2]);
    let final_position = (s.r[0] - start[0]).hypot(s.r[1] - start[1]);
    let final_speed = s.rdot[0].hypot(s.rdot[1]);
    // the last time the attitude was outside the band about its final value
    let (theta_end, phi_end) = (s.x[1], s.x[2]);
    let settled_at = attitude
        .iter()
        .rev()
        .find(|(_, th, ph)| (th - theta_end).hypot(ph - phi_end) > SETTLE_BAND)
        .map_or(0.0, |(t, _, _)| (t + cfg.step).min(r.t));
    let touched = r.touchdown.is_some();
    let settled = settled_at <= r.t - SETTLED_FOR;
    let held = !touched
        && !r.on_ground
        && settled
        && final_tilt < HELD_TILT
        && (s.r[2] - start[2]).abs() < HELD_ALTITUDE;
    let outcome = if held {
        if class == Class::Spin {
            Outcome::HeldSpinning
        } else {
            Outcome::Held
        }
    } else if let Some(td) = r.touchdown {
        if r.on_ground && td.impact_speed <= GENTLE_TOUCHDOWN && td.tilt < HELD_TILT {
            Outcome::Landed
        } else {
            Outcome::Crashed
        }
    } else if r.landing_started.is_some() {
        Outcome::Landing
    } else {
        Outcome::Lost
    };
    Row {
        flight: flight.index,
        flights: total,
        frame,
        spin_pattern,
        failed,
        disturbance: flight.disturbance,
        fault_type: r.allocation.fault_type.label().to_string(),
        class,
        operating_point: operating_point_label(r.allocation.method).to_string(),
        psi_dot_equilibrium: r.allocation.psi_dot_equilibrium_or_zero(),
        outcome,
        held,
        position_held: held && final_position < POSITION_HELD && final_speed < POSITION_STILL,
        peak_tilt,
        final_tilt,
        peak_position_error: peak_position,
        final_position_error: final_position,
        final_speed,
        max_altitude_error: r.max_altitude_deviation,
        settling_time: held.then_some(settled_at),
        time_to_land: r.touchdown.map(|t| t.time),
        impact_speed: r.touchdown.map(|t| t.impact_speed),
        saturated_share: if r.steps > 0 {
            r.saturated_steps as f64 / r.steps as f64
        } else {
            0.0
        },
        steps: r.steps,
        error: r.stabilizer_error.unwrap_or_default(),
    }
}

/// Counts of one frame's fault sets and flights.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameSummary {
    pub frame: String,
    pub fault_sets: usize,
    pub flights: usize,
    /// Fault sets per class (hold, spin, land, infeasible, no_law).
    pub sets_by_class: Vec<(Class, usize)>,
    /// Flights per outcome.
    pub flights_by_outcome: Vec<(Outcome, usize)>,
    /// Fault sets where every disturbance ended as the class expects
    /// ([`Class::expected`]).
    pub sets_as_expected: usize,
    /// Fault sets held (or held spinning) from every disturbance.
    pub sets_held: usize,
    /// Fault sets whose position was held from every disturbance.
    pub sets_position_held: usize,
    /// Fault sets, in order, that did not end as their class expects from
    /// some disturbance, with that disturbance and outcome.
    pub unexpected: Vec<String>,
}

impl FrameSummary {
    pub fn class_count(&self, c: Class) -> usize {
        self.sets_by_class
            .iter()
            .find(|(k, _)| *k == c)
            .map_or(0, |(_, n)| *n)
    }
    pub fn outcome_count(&self, o: Outcome) -> usize {
        self.flights_by_outcome
            .iter()
            .find(|(k, _)| *k == o)
            .map_or(0, |(_, n)| *n)
    }
}

/// Summarize rows by frame (frames in order of first appearance, fault sets
/// in row order).
pub fn summarize(rows: &[Row]) -> Vec<FrameSummary> {
    let mut frames: Vec<String> = Vec::new();
    for r in rows {
        if !frames.contains(&r.frame) {
            frames.push(r.frame.clone());
        }
    }
    frames
        .into_iter()
        .map(|frame| {
            let mine: Vec<&Row> = rows.iter().filter(|r| r.frame == frame).collect();
            let mut sets: Vec<&str> = Vec::new();
            for r in &mine {
                if !sets.contains(&r.failed.as_str()) {
                    sets.push(&r.failed);
                }
            }
            let mut s = FrameSummary {
                frame: frame.clone(),
                fault_sets: sets.len(),
                flights: mine.len(),
                sets_by_class: Class::ALL.iter().map(|&c| (c, 0)).collect(),
                flights_by_outcome: Outcome::ALL
                    .iter()
                    .map(|&o| (o, mine.iter().filter(|r| r.outcome == o).count()))
                    .collect(),
                ..Default::default()
            };
            for set in sets {
                let flown: Vec<&&Row> = mine.iter().filter(|r| r.failed == set).collect();
                let class = flown[0].class;
                if let Some(e) = s.sets_by_class.iter_mut().find(|(c, _)| *c == class) {
                    e.1 += 1;
                }
                let odd: Vec<String> = flown
                    .iter()
                    .filter(|r| r.outcome != class.expected())
                    .map(|r| format!("{} {}", r.disturbance, r.outcome.name()))
                    .collect();
                if odd.is_empty() {
                    s.sets_as_expected += 1;
                } else {
                    s.unexpected.push(format!(
                        "{} ({}): {}",
                        flown[0].fault_label(),
                        class.name(),
                        odd.join(", ")
                    ));
                }
                if flown.iter().all(|r| r.held) {
                    s.sets_held += 1;
                }
                if flown.iter().all(|r| r.position_held) {
                    s.sets_position_held += 1;
                }
            }
            s
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_thesis::frame::FrameKind;

    fn one(kind: FrameKind, failed: &[u32], d: Disturbance) -> Row {
        one_with(kind, failed, d, &SweepConfig::default())
    }

    fn one_with(kind: FrameKind, failed: &[u32], d: Disturbance, cfg: &SweepConfig) -> Row {
        let f = Flight {
            index: 0,
            frame: Frame::physical(kind),
            fault_set: FaultSet::new(kind, failed).unwrap(),
            disturbance: d,
            partial: PartialFaults::none(),
        };
        fly(&f, 1, cfg)
    }

    #[test]
    fn the_shards_partition_the_thesis_sweep() {
        let frames: Vec<FrameSets> = FrameKind::ALL
            .iter()
            .map(|&k| (Frame::physical(k), None))
            .collect();
        let all = flights(&frames, &Disturbance::ALL);
        assert_eq!(all.len(), 300 * 6);
        let mut seen = vec![0; all.len()];
        for i in 0..7 {
            let part = shard(all.clone(), i, 7).unwrap();
            // balanced within one flight
            assert!(part.len() == all.len() / 7 || part.len() == all.len() / 7 + 1);
            for f in part {
                seen[f.index] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
        assert!(shard(all.clone(), 3, 3).is_err());
        assert!(shard(all, 0, 0).is_err());
    }

    #[test]
    fn a_held_flight_settles_and_a_pitch_disturbance_peaks_at_one_degree() {
        let r = one(FrameKind::Hexa, &[1], Disturbance::PitchUp);
        assert_eq!(r.class, Class::Hold, "{r:?}");
        assert_eq!(r.outcome, Outcome::Held, "{r:?}");
        assert!(
            (r.peak_tilt - ONE_DEGREE).abs() < 1e-3 * ONE_DEGREE,
            "{r:?}"
        );
        let settle = r.settling_time.unwrap();
        assert!(settle > 0.1 && settle < 3.0, "{r:?}");
        assert_eq!(r.steps, 10_000);
        assert_eq!(r.operating_point, "thesis");
        assert!(r.time_to_land.is_none());
    }

    #[test]
    fn an_adjacent_pair_lands_and_an_infeasible_quad_crashes() {
        let r = one(FrameKind::Hexa, &[1, 2], Disturbance::RollDown);
        assert_eq!(r.class, Class::Land, "{r:?}");
        assert_eq!(r.outcome, Outcome::Landed, "{r:?}");
        let t = r.time_to_land.unwrap();
        // 2 m at 0.3 m/s
        assert!(t > 6.0 && t < 9.5, "{r:?}");
        assert!(r.impact_speed.unwrap() <= GENTLE_TOUCHDOWN);
        assert!(!r.held && r.settling_time.is_none());
        let r = one(FrameKind::Quad, &[1, 2], Disturbance::PitchUp);
        assert_eq!(r.class, Class::Infeasible);
        assert_eq!(r.outcome, Outcome::Crashed);
        // free fall from 2 m: √(2 g h) ≈ 6.3 m/s, a little less with drag
        assert!(r.impact_speed.unwrap() > 5.5, "{r:?}");
    }

    #[test]
    fn a_world_fixed_push_drifts_a_vehicle_without_position_hold() {
        let r = one(FrameKind::Quad, &[2], Disturbance::ForceStep);
        assert_eq!(r.class, Class::Spin, "{r:?}");
        assert!(r.psi_dot_equilibrium < -7.0, "{r:?}");
        assert_eq!(r.outcome, Outcome::HeldSpinning, "{r:?}");
        // 1 N for 9 s against the drag: it is pushed along world E1 even
        // though its body turns at ψ̇* under the push
        assert!(r.final_position_error > 0.5, "{r:?}");
        assert!(!r.position_held);
        // position hold takes most of it back (no integrator: an offset stays)
        let on = SweepConfig {
            position_hold: true,
            ..SweepConfig::default()
        };
        let held = one_with(FrameKind::Quad, &[2], Disturbance::ForceStep, &on);
        assert!(
            held.final_position_error < 0.5 * r.final_position_error,
            "{held:?} vs {r:?}"
        );
    }

    #[test]
    fn upsets_are_recovered_and_position_held_after_a_one_degree_tilt() {
        let r = one(FrameKind::Hexa, &[1], Disturbance::UpsideDown);
        assert_eq!(r.outcome, Outcome::Held, "{r:?}");
        let r = one(FrameKind::Octo, &[], Disturbance::Pitch80Tumbling);
        assert_eq!(r.outcome, Outcome::Held, "{r:?}");
        let on = SweepConfig {
            position_hold: true,
            ..SweepConfig::default()
        };
        let r = one_with(FrameKind::Hexa, &[1], Disturbance::PitchUp, &on);
        assert!(r.position_held, "{r:?}");
    }

    #[test]
    fn the_summary_counts_sets_and_flags_unexpected_outcomes() {
        let mut rows = vec![
            one(FrameKind::Hexa, &[1], Disturbance::PitchUp),
            one(FrameKind::Hexa, &[1], Disturbance::TorqueImpulse),
            one(FrameKind::Hexa, &[1, 2], Disturbance::PitchUp),
        ];
        let s = summarize(&rows);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].fault_sets, 2);
        assert_eq!(s[0].class_count(Class::Hold), 1);
        assert_eq!(s[0].class_count(Class::Land), 1);
        assert_eq!(s[0].sets_as_expected, 2, "{s:?}");
        assert_eq!(s[0].sets_held, 1);
        rows[1].outcome = Outcome::Lost;
        rows[1].held = false;
        let s = summarize(&rows);
        assert_eq!(s[0].sets_as_expected, 1);
        assert_eq!(s[0].sets_held, 0);
        assert_eq!(
            s[0].unexpected,
            vec!["{1} (hold): torque-impulse lost".to_string()]
        );
    }
}
