//! The robustness map (issue 23; docs/uncertainty.md): every fault set flown
//! on N plants drawn from ranges of model error, delay and wind, each with
//! one seeded standard disturbance, with position hold. A draw counts when
//! the drawn plant still has an operating point with margin (the LP of
//! [`multirotor_thesis::tilt_margin`] on the drawn parameters, [`truth_margin`]); the map
//! is the share of those that held. Every draw is written as the
//! `plant_node simulate` command line that flies it again ([`replay`]).
//!
//! The ranges come from a YAML file ([`Uncertainty::from_yaml`]); the keys
//! are the `simulate` flags of model error (`mass_scale`, `inertia_scale`,
//! `thrust_scale`, `moment_scale`, `cog_offset`, `drag_scale`) and
//! `motor_time_constant`, `state_delay`, `wind_speed`, `turbulence`:
//!
//! - a number range `[low, high]` is drawn uniformly (a single number: fixed);
//! - `inertia_scale`: each of I11, I22, I33 drawn on its own from the range;
//! - `thrust_scale`: each motor drawn on its own from the range;
//! - `cog_offset`: the *distance* of the centre of mass from the geometric
//!   centre (m), in any direction: uniform in the ball (the shell for
//!   `low > 0`) of those radii, in body axes;
//! - `state_delay`: rounded to whole steps;
//! - `wind_speed` (m/s): horizontal, its direction uniform in [0, 2π);
//! - `turbulence`: `none` (steady wind), `today` (Dryden with W20 = the
//!   drawn wind speed, the rule `--turbulence-seed` alone gives), `light`,
//!   `moderate`, `severe`, or a list of these to draw from; a seed is drawn
//!   for each draw.
//!
//! Keys left out are not drawn (the nominal value). Every draw is a pure
//! function of (seed, frame, fault set, draw number): the map is the same
//! whatever the thread count or the shard, and a fault set's draws do not
//! depend on which other sets are flown.

use serde::{Deserialize, Serialize};

use crate::mismatch::Mismatch;
use crate::scenario::{run, Scenario};
use crate::sweep::{self, Class, Disturbance, FrameSets, SweepConfig};
use crate::wind::Turbulence;
use multirotor_thesis::allocation::FaultType;
use multirotor_thesis::dynamics::z_matrix;
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::{Frame, MotorVector, SpinPattern, MAX_MOTORS};
use multirotor_thesis::partial::PartialFaults;
use multirotor_thesis::tilt_margin::OperatingPoints;

/// A closed range `[low, high]` drawn uniformly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    pub low: f64,
    pub high: f64,
}

impl Range {
    pub fn fixed(v: f64) -> Self {
        Range { low: v, high: v }
    }
}

/// The turbulence of a draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TurbulenceChoice {
    /// Steady wind.
    None,
    /// Dryden with W20 = the mean wind's speed (`--turbulence-seed` alone).
    Today,
    /// An intensity of MIL-HDBK-1797 (`--turbulence`).
    Intensity(Turbulence),
}

impl TurbulenceChoice {
    fn parse(s: &str) -> Option<Self> {
        match s {
            "none" => Some(TurbulenceChoice::None),
            "today" => Some(TurbulenceChoice::Today),
            other => other.parse().ok().map(TurbulenceChoice::Intensity),
        }
    }
    pub fn label(self) -> &'static str {
        match self {
            TurbulenceChoice::None => "none",
            TurbulenceChoice::Today => "today",
            TurbulenceChoice::Intensity(t) => t.label(),
        }
    }
}

/// The ranges a plant is drawn from (None: not drawn, the nominal value).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Uncertainty {
    pub mass_scale: Option<Range>,
    /// Each of I11, I22, I33 on its own.
    pub inertia_scale: Option<Range>,
    /// Each motor on its own.
    pub thrust_scale: Option<Range>,
    pub moment_scale: Option<Range>,
    /// The distance of the centre of mass from the geometric centre (m), any direction.
    pub cog_offset: Option<Range>,
    pub drag_scale: Option<Range>,
    /// The plant's motor lag (s); the controller does not use it.
    pub motor_time_constant: Option<Range>,
    /// The state the controller sees is this late (s, whole steps).
    pub state_delay: Option<Range>,
    /// Horizontal wind (m/s), direction uniform.
    pub wind_speed: Option<Range>,
    /// Drawn from these (empty: steady wind).
    pub turbulence: Vec<TurbulenceChoice>,
}

/// The keys of the YAML file, in the order of the docs.
pub const KEYS: [&str; 10] = [
    "mass_scale",
    "inertia_scale",
    "thrust_scale",
    "moment_scale",
    "cog_offset",
    "drag_scale",
    "motor_time_constant",
    "state_delay",
    "wind_speed",
    "turbulence",
];

fn invalid(name: &str, reason: String) -> ModelError {
    ModelError::InvalidParameter {
        name: name.into(),
        reason,
    }
}

fn yaml_number(y: &yaml_rust2::Yaml) -> Option<f64> {
    match y {
        yaml_rust2::Yaml::Integer(i) => Some(*i as f64),
        yaml_rust2::Yaml::Real(_) => y.as_f64(),
        _ => None,
    }
}

impl Uncertainty {
    /// Read the ranges from YAML: a map of [`KEYS`] to `[low, high]` (or one
    /// number; `turbulence` to a name or a list of names). An unknown key,
    /// a range that is not two finite numbers with low ≤ high, or a value
    /// out of what the plant accepts is refused, naming the key.
    pub fn from_yaml(text: &str) -> Result<Self, ModelError> {
        use yaml_rust2::{Yaml, YamlLoader};
        let docs = YamlLoader::load_from_str(text)
            .map_err(|e| invalid("uncertainty", format!("not YAML: {e}")))?;
        let mut u = Uncertainty::default();
        let map = match docs.first() {
            None | Some(Yaml::Null) => return Ok(u),
            Some(Yaml::Hash(h)) => h,
            Some(_) => {
                return Err(invalid(
                    "uncertainty",
                    format!("expected a map of {}", KEYS.join(", ")),
                ))
            }
        };
        for (k, v) in map {
            let Some(key) = k.as_str() else {
                return Err(invalid(
                    "uncertainty",
                    format!("a key that is not a name: {k:?}"),
                ));
            };
            if !KEYS.contains(&key) {
                return Err(invalid(
                    key,
                    format!(
                        "unknown key `{key}` in the uncertainty file (expected one of {})",
                        KEYS.join(", ")
                    ),
                ));
            }
            if key == "turbulence" {
                let names: Vec<&Yaml> = match v {
                    Yaml::Array(a) => a.iter().collect(),
                    other => vec![other],
                };
                let mut choices = Vec::new();
                for n in names {
                    let c = n.as_str().and_then(TurbulenceChoice::parse).ok_or_else(|| {
                        invalid(
                            key,
                            format!(
                                "{n:?}: expected none, today, light, moderate or severe (or a list of them)"
                            ),
                        )
                    })?;
                    choices.push(c);
                }
                u.turbulence = choices;
                continue;
            }
            let range = match v {
                Yaml::Array(a) => match a.as_slice() {
                    [lo, hi] => match (yaml_number(lo), yaml_number(hi)) {
                        (Some(low), Some(high)) => Range { low, high },
                        _ => {
                            return Err(invalid(
                                key,
                                format!("expected [low, high] of numbers, got {v:?}"),
                            ))
                        }
                    },
                    _ => {
                        return Err(invalid(
                            key,
                            format!("expected [low, high], got {} values", a.len()),
                        ))
                    }
                },
                other => match yaml_number(other) {
                    Some(x) => Range::fixed(x),
                    None => {
                        return Err(invalid(
                            key,
                            format!("expected [low, high] or a number, got {other:?}"),
                        ))
                    }
                },
            };
            let slot = match key {
                "mass_scale" => &mut u.mass_scale,
                "inertia_scale" => &mut u.inertia_scale,
                "thrust_scale" => &mut u.thrust_scale,
                "moment_scale" => &mut u.moment_scale,
                "cog_offset" => &mut u.cog_offset,
                "drag_scale" => &mut u.drag_scale,
                "motor_time_constant" => &mut u.motor_time_constant,
                "state_delay" => &mut u.state_delay,
                _ => &mut u.wind_speed,
            };
            *slot = Some(range);
        }
        u.validate()?;
        Ok(u)
    }

    /// Each range finite with low ≤ high and within what the plant accepts
    /// (the bounds of [`Mismatch::validate`]; the delay ≤ 1 s, the wind ≤ 30 m/s).
    pub fn validate(&self) -> Result<(), ModelError> {
        use crate::mismatch::MAX_SCALE;
        let scale = (1.0 / MAX_SCALE, MAX_SCALE);
        let checks: [(&str, Option<Range>, (f64, f64)); 9] = [
            ("mass_scale", self.mass_scale, scale),
            ("inertia_scale", self.inertia_scale, scale),
            ("thrust_scale", self.thrust_scale, (1e-3, MAX_SCALE)),
            ("moment_scale", self.moment_scale, scale),
            ("cog_offset", self.cog_offset, (0.0, 1.0)),
            ("drag_scale", self.drag_scale, (0.0, MAX_SCALE)),
            ("motor_time_constant", self.motor_time_constant, (0.0, 1.0)),
            ("state_delay", self.state_delay, (0.0, 1.0)),
            ("wind_speed", self.wind_speed, (0.0, 30.0)),
        ];
        for (name, r, (lo, hi)) in checks {
            let Some(r) = r else { continue };
            if !(r.low.is_finite() && r.high.is_finite() && r.low <= r.high) {
                return Err(invalid(
                    name,
                    format!("need finite low ≤ high, got [{}, {}]", r.low, r.high),
                ));
            }
            if r.low < lo || r.high > hi {
                return Err(invalid(
                    name,
                    format!("[{}, {}] is outside [{lo}, {hi}]", r.low, r.high),
                ));
            }
        }
        Ok(())
    }
}

/// SplitMix64 (Steele, Lea, Flood, 2014): one draw's numbers.
#[derive(Debug, Clone)]
struct Rng(u64);

impl Rng {
    /// The generator of draw `k` of a fault set of a frame, for `seed`:
    /// the key hashed (FNV-1a) and mixed with the seed.
    fn for_draw(seed: u64, frame: &Frame, faults: &FaultSet, k: usize) -> Rng {
        let key = format!("{}/{}/{k}", frame.label(), faults.label());
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in key.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        let mut r = Rng(seed ^ h);
        r.next_u64();
        r
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, r: Range) -> f64 {
        r.low + (r.high - r.low) * self.uniform()
    }
}

/// `x` to `digits` decimals: drawn values are rounded so that the replay
/// line is short and flies exactly the drawn plant.
fn round(x: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    let r = (x * s).round() / s;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// One drawn plant and its disturbance.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    pub mismatch: Mismatch,
    /// The plant's motor lag (s); None: the frame's.
    pub motor_time_constant: Option<f64>,
    /// s, whole steps.
    pub state_delay: f64,
    /// World frame, horizontal (m/s).
    pub wind: [f64; 3],
    pub turbulence: TurbulenceChoice,
    /// The turbulence's seed (with turbulence).
    pub turbulence_seed: Option<u64>,
    pub disturbance: Disturbance,
}

impl Uncertainty {
    /// Draw `k` of a fault set (`seed`; the state delay in whole `step`s,
    /// the disturbance one of `disturbances`). Every quantity is drawn in a
    /// fixed order whether its key is given or not, so that adding a key
    /// does not change the others' draws.
    pub fn draw(
        &self,
        frame: &Frame,
        faults: &FaultSet,
        seed: u64,
        k: usize,
        disturbances: &[Disturbance],
        step: f64,
    ) -> Draw {
        let mut rng = Rng::for_draw(seed, frame, faults, k);
        // one number from the generator whether the key is given or not
        fn one(rng: &mut Rng, r: Option<Range>, digits: i32) -> Option<f64> {
            let x = rng.uniform();
            r.map(|r| round(r.low + (r.high - r.low) * x, digits))
        }
        let mut m = Mismatch::default();
        if let Some(v) = one(&mut rng, self.mass_scale, 4) {
            m.mass_scale = v;
        }
        for i in 0..3 {
            if let Some(v) = one(&mut rng, self.inertia_scale, 4) {
                m.inertia_scale[i] = v;
            }
        }
        let thrust: Vec<Option<f64>> = (0..MAX_MOTORS)
            .map(|_| one(&mut rng, self.thrust_scale, 4))
            .collect();
        if self.thrust_scale.is_some() {
            m.thrust_scale = thrust[..frame.motors()]
                .iter()
                .map(|v| v.unwrap_or(1.0))
                .collect();
        }
        if let Some(v) = one(&mut rng, self.moment_scale, 4) {
            m.moment_scale = v;
        }
        // uniform in the ball (shell) of radii [low, high]: r³ uniform, the
        // direction uniform on the sphere
        let (a, b, c) = (rng.uniform(), rng.uniform(), rng.uniform());
        if let Some(r) = self.cog_offset {
            let cube = r.low.powi(3) + (r.high.powi(3) - r.low.powi(3)) * a;
            let radius = cube.cbrt();
            let z = 2.0 * b - 1.0;
            let phi = std::f64::consts::TAU * c;
            let s = (1.0 - z * z).max(0.0).sqrt();
            let v = [radius * s * phi.cos(), radius * s * phi.sin(), radius * z];
            m.cog_offset = v.map(|x| round(x, 5));
            // rounding must not leave the ball: toward the centre instead
            let n = m.cog_offset.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n > r.high {
                m.cog_offset = v.map(|x| (x * 1e5).trunc() / 1e5);
            }
        }
        if let Some(v) = one(&mut rng, self.drag_scale, 4) {
            m.drag_scale = v;
        }
        let motor_time_constant = one(&mut rng, self.motor_time_constant, 4);
        let state_delay =
            one(&mut rng, self.state_delay, 9).map_or(0.0, |d| round((d / step).round() * step, 9));
        let speed = rng.range(self.wind_speed.unwrap_or(Range::fixed(0.0)));
        let dir = std::f64::consts::TAU * rng.uniform();
        let wind = match self.wind_speed {
            Some(_) => [
                round(speed * dir.cos(), 3),
                round(speed * dir.sin(), 3),
                0.0,
            ],
            None => [0.0; 3],
        };
        let pick = rng.next_u64();
        let turbulence = match self.turbulence.len() {
            0 => TurbulenceChoice::None,
            n => self.turbulence[(pick % n as u64) as usize],
        };
        let tseed = rng.next_u64() % 1_000_000;
        let turbulence_seed = (turbulence != TurbulenceChoice::None).then_some(tseed);
        let pick = rng.next_u64();
        let disturbance = match disturbances.len() {
            0 => Disturbance::PitchUp,
            n => disturbances[(pick % n as u64) as usize],
        };
        Draw {
            mismatch: m,
            motor_time_constant,
            state_delay,
            wind,
            turbulence,
            turbulence_seed,
            disturbance,
        }
    }
}

/// The drawn plant's frame: the frame with the drawn motor lag.
fn drawn_frame(frame: &Frame, d: &Draw) -> Result<Frame, ModelError> {
    match d.motor_time_constant {
        Some(tau) => frame.clone().with_motor_time_constant(tau),
        None => Ok(frame.clone()),
    }
}

/// The drawn plant's operating point at hover, on the drawn parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPoint {
    /// The tilt margin (rad/s²) of its best static operating point (keeping
    /// yaw or giving it up, the larger; [`multirotor_thesis::tilt_margin`]); None when
    /// no point within the motor limits holds the rows.
    pub tilt_margin: Option<f64>,
    /// How much more thrust than the hover's the remaining motors give with
    /// pitch and roll torque held at 0 (yaw free), as a share of the hover's
    /// (0.04: 4 % more); None as above.
    pub thrust_headroom: Option<f64>,
    /// Margins at or below this are 0 (rad/s², the LP's tolerance).
    pub tolerance: f64,
}

/// Thrust headroom at or below this share is none.
pub const MIN_HEADROOM: f64 = 1e-6;

impl TruthPoint {
    /// Has the plant an operating point with margin? A point within the
    /// limits with thrust to spare, and a tilt margin unless the vehicle is
    /// flown spinning (`spins`: the spin's gyroscopic coupling takes back
    /// the tilt directions no motor reaches, docs/physics.md).
    pub fn keeps_margin(&self, spins: bool) -> bool {
        let tilt = self.tilt_margin.is_some_and(|m| m > self.tolerance);
        let thrust = self.thrust_headroom.is_some_and(|h| h > MIN_HEADROOM);
        thrust && (tilt || (spins && self.tilt_margin.is_some()))
    }
}

/// The operating point of the drawn plant: the LP of [`multirotor_thesis::tilt_margin`]
/// on the *drawn* parameters — mass, inertia, each motor's thrust and
/// moment, k_M, the centre-of-mass torque of the thrust — at hover, the
/// thrust row asking `1/cos δ` of the weight for the tilt δ at which the
/// drag of the drawn wind is balanced (the rule of
/// [`multirotor_control::position::tilt_limit_from_margin`]), and its thrust headroom.
pub fn truth_point(frame: &Frame, faults: &FaultSet, d: &Draw) -> Result<TruthPoint, ModelError> {
    let mut dynamics = d
        .mismatch
        .truth_dynamics(&drawn_frame(frame, d)?, *faults)?;
    let truth = dynamics.frame().clone();
    let p = *truth.params();
    let remaining = faults.remaining_motors();
    // the body torque of each motor about the centre of mass: S_rot's column
    // and the thrust's lever arm −d × f
    let thrust = *dynamics.thrust_row();
    let mut torque = *dynamics.s_rot();
    for j in 0..MAX_MOTORS {
        let t = dynamics.cog_torque(&nalgebra::Vector3::new(0.0, 0.0, thrust[j]));
        for r in 0..3 {
            torque[(r, j)] += t[r];
        }
    }
    let none = TruthPoint {
        tilt_margin: None,
        thrust_headroom: None,
        tolerance: 0.0,
    };
    let Some(z) = z_matrix(&truth.inertia(), 0.0, 0.0) else {
        return Ok(none);
    };
    let w = z * torque;
    let mut rows = nalgebra::SMatrix::<f64, 4, MAX_MOTORS>::zeros();
    for j in 0..MAX_MOTORS {
        for r in 0..3 {
            rows[(r, j)] = w[(r, j)];
        }
        rows[(3, j)] = thrust[j] / p.mass;
    }
    // the tilt that holds against the wind's drag at hover
    let total: f64 = remaining.iter().map(|&j| thrust[j]).sum();
    let cos_tilt = if d.wind != [0.0; 3] && total > 0.0 {
        let u_hover = p.mass * p.g / total;
        let u = MotorVector::from_fn(|j, _| if faults.is_failed(j) { 0.0 } else { u_hover });
        dynamics.set_wind(d.wind)?;
        let s = multirotor_thesis::dynamics::State::at_rest([0.0; 3], [0.0, 0.0, 2.0]).to_vector();
        let drag = dynamics
            .aero_wrench(&s, &u)
            .map_or(0.0, |a| a.force[0].hypot(a.force[1]));
        p.mass * p.g / (p.mass * p.g).hypot(drag)
    } else {
        1.0
    };
    let need = p.g / cos_tilt;
    let ops = OperatingPoints {
        rows: &rows,
        b: [0.0, 0.0, 0.0, need],
        remaining: &remaining,
        u_min: p.u_min,
        u_max: p.u_max,
    };
    let tilt_margin = [true, false]
        .into_iter()
        .filter_map(|keeps_yaw| ops.best(keeps_yaw).map(|b| b.margin))
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
    let thrust_headroom = tilt_margin
        .and_then(|_| most_thrust(&rows, &remaining, p.u_min, p.u_max))
        .map(|a| a / need - 1.0);
    Ok(TruthPoint {
        tilt_margin,
        thrust_headroom,
        tolerance: ops.tolerance(),
    })
}

/// The largest vertical acceleration (m/s², row 3 of `rows`) the remaining
/// motors give within `[u_min, u_max]` with the pitch and roll rows at 0
/// (yaw free). None if the LP fails.
fn most_thrust(
    rows: &nalgebra::SMatrix<f64, 4, MAX_MOTORS>,
    remaining: &[usize],
    u_min: f64,
    u_max: f64,
) -> Option<f64> {
    use microlp::{ComparisonOp, OptimizationDirection, Problem};
    let span = u_max - u_min;
    if !(span.is_finite() && span > 0.0) || remaining.is_empty() {
        return None;
    }
    let solve = || {
        // v_j = (u_j − u_min)/span in [0, 1]; rows scaled to unit coefficients
        let mut lp = Problem::new(OptimizationDirection::Maximize);
        let top = remaining
            .iter()
            .fold(0.0f64, |m, &j| m.max(rows[(3, j)].abs() * span))
            .max(1e-300);
        let v: Vec<_> = remaining
            .iter()
            .map(|&j| lp.add_var(rows[(3, j)] * span / top, (0.0, 1.0)))
            .collect();
        for r in [1, 2] {
            let s = remaining
                .iter()
                .fold(0.0f64, |m, &j| m.max(rows[(r, j)].abs() * span));
            if s == 0.0 {
                continue;
            }
            let expr: Vec<_> = remaining
                .iter()
                .zip(&v)
                .map(|(&j, &x)| (x, rows[(r, j)] * span / s))
                .collect();
            let rhs = -u_min * remaining.iter().map(|&j| rows[(r, j)]).sum::<f64>() / s;
            lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, rhs);
        }
        lp.solve().ok().map(|sol| {
            sol.objective() * top + u_min * remaining.iter().map(|&j| rows[(3, j)]).sum::<f64>()
        })
    };
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve))
        .ok()
        .flatten()
}

/// How a robustness map is flown.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyConfig {
    /// Duration, step, altitude, the stabilizer, integral action (position
    /// hold is always on).
    pub sweep: SweepConfig,
    pub uncertainty: Uncertainty,
    pub seed: u64,
    /// The disturbances a draw picks one of (the standard six by default).
    pub disturbances: Vec<Disturbance>,
    /// The position error counts from this time (s).
    pub stats_from: f64,
    /// A draw holds when its position stays within this (m, 3-D) from `stats_from` on.
    pub hold_radius: f64,
    /// Flags of `simulate` the model does not know (the stabilizer's design,
    /// `--no-drag`), appended to every replay line as given.
    pub extra_flags: String,
}

impl UncertaintyConfig {
    /// The defaults of `plant_node sweep --uncertainty`: the sweep's
    /// flights with position hold, statistics over the second half, 0.5 m.
    pub fn new(uncertainty: Uncertainty, seed: u64) -> Self {
        let sweep = SweepConfig {
            position_hold: true,
            ..SweepConfig::default()
        };
        UncertaintyConfig {
            stats_from: 0.5 * sweep.duration,
            sweep,
            uncertainty,
            seed,
            disturbances: Disturbance::ALL.to_vec(),
            hold_radius: DEFAULT_HOLD_RADIUS,
            extra_flags: String::new(),
        }
    }
}

/// The default hold radius (m).
pub const DEFAULT_HOLD_RADIUS: f64 = 0.5;

/// One flight of the map: a fault set and a draw number.
#[derive(Debug, Clone)]
pub struct UncertainFlight {
    /// Index in the whole map's list (shards keep it).
    pub index: usize,
    pub frame: Frame,
    pub fault_set: FaultSet,
    pub draw: usize,
}

/// The whole map's list: per frame, per fault set (the thesis's unless
/// given), draws 0 … n − 1.
pub fn flights(frames: &[FrameSets], draws: usize) -> Vec<UncertainFlight> {
    let mut out = Vec::new();
    for (frame, sets) in frames {
        let sets = match sets {
            Some(s) => s.clone(),
            None => FaultSet::all_in_thesis(frame.kind()),
        };
        for f in sets {
            for k in 0..draws {
                out.push(UncertainFlight {
                    index: out.len(),
                    frame: frame.clone(),
                    fault_set: f,
                    draw: k,
                });
            }
        }
    }
    out
}

/// The scenario a draw flies (what its [`replay`] line flies).
pub fn scenario(
    flight: &UncertainFlight,
    d: &Draw,
    cfg: &UncertaintyConfig,
) -> Result<Scenario, ModelError> {
    let f = sweep::Flight {
        index: flight.index,
        frame: drawn_frame(&flight.frame, d)?,
        fault_set: flight.fault_set,
        disturbance: d.disturbance,
        partial: PartialFaults::none(),
    };
    let on = SweepConfig {
        position_hold: true,
        ..cfg.sweep
    };
    let mut sc = sweep::scenario(&f, &on);
    sc.mismatch = d.mismatch.clone();
    sc.state_delay = d.state_delay;
    sc.wind = d.wind;
    sc.turbulence_seed = d.turbulence_seed;
    sc.turbulence = match d.turbulence {
        TurbulenceChoice::Intensity(t) => Some(t),
        _ => None,
    };
    sc.stats_from = cfg.stats_from;
    // what happens after a crash or once beyond the radius changes nothing
    sc.stop_when_lost = Some(cfg.hold_radius);
    Ok(sc)
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// The `plant_node simulate` command line that flies the draw again: its
/// JSON's `position_error_max` is the row's.
pub fn replay(flight: &UncertainFlight, d: &Draw, cfg: &UncertaintyConfig) -> String {
    let frame = &flight.frame;
    let mut a = vec![
        "plant_node simulate".to_string(),
        format!("--frame {}", frame.kind().name()),
    ];
    let pattern = frame.spin_pattern();
    if pattern != SpinPattern::alternating(frame.kind()) {
        a.push(format!("--spin-pattern {pattern}"));
    }
    let failed = flight.fault_set.failed_motors();
    if !failed.is_empty() {
        let f: Vec<String> = failed.iter().map(|m| m.to_string()).collect();
        a.push(format!("--failed {}", f.join(",")));
    }
    let s = &cfg.sweep;
    a.push("--stabilize".into());
    a.push(format!("--duration {} --step {}", s.duration, s.step));
    a.push(format!("--initial-position 0,0,{}", s.altitude));
    a.push(format!("--disturbance {}", d.disturbance.name()));
    if !s.integral {
        a.push("--no-integral".into());
    }
    let flags = d.mismatch.flags();
    if !flags.is_empty() {
        a.push(flags);
    }
    if let Some(tau) = d.motor_time_constant {
        a.push(format!("--motor-time-constant {tau}"));
    }
    if d.state_delay > 0.0 {
        a.push(format!("--state-delay {}", d.state_delay));
    }
    if d.wind != [0.0; 3] {
        a.push(format!("--wind {}", list(&d.wind)));
    }
    if let TurbulenceChoice::Intensity(t) = d.turbulence {
        a.push(format!("--turbulence {}", t.label()));
    }
    if let Some(seed) = d.turbulence_seed {
        a.push(format!("--turbulence-seed {seed}"));
    }
    a.push(format!("--stats-from {}", cfg.stats_from));
    a.push(format!("--stop-when-lost {}", cfg.hold_radius));
    if !cfg.extra_flags.is_empty() {
        a.push(cfg.extra_flags.clone());
    }
    a.push("--json".into());
    a.join(" ")
}

/// What a draw did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DrawOutcome {
    /// In the air throughout, position hold flying, within the hold radius from `stats_from` on.
    Held,
    /// In the air, but farther than the hold radius (or position hold gave up).
    Drifted,
    /// Cannot hold the operating point: landing (or landed).
    Landing,
    /// Touched the ground.
    Crashed,
    /// The integration stopped (θ at ±π/2) or the loop could not be built.
    Lost,
    /// Not flown: the drawn plant has no operating point with margin.
    NoMargin,
}

impl DrawOutcome {
    pub const ALL: [DrawOutcome; 6] = [
        DrawOutcome::Held,
        DrawOutcome::Drifted,
        DrawOutcome::Landing,
        DrawOutcome::Crashed,
        DrawOutcome::Lost,
        DrawOutcome::NoMargin,
    ];
    pub fn name(self) -> &'static str {
        match self {
            DrawOutcome::Held => "held",
            DrawOutcome::Drifted => "drifted",
            DrawOutcome::Landing => "landing",
            DrawOutcome::Crashed => "crashed",
            DrawOutcome::Lost => "lost",
            DrawOutcome::NoMargin => "no_margin",
        }
    }
}

/// One draw, flown and measured: one line of the map's CSV.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawRow {
    /// Index in the whole map, and the whole map's number of flights.
    pub flight: usize,
    pub flights: usize,
    pub frame: String,
    pub spin_pattern: String,
    /// Failed motors, space separated.
    pub failed: String,
    pub draw: usize,
    pub seed: u64,
    /// How the nominal vehicle is flown (the certain-model map's class).
    pub class: Class,
    pub disturbance: Disturbance,
    pub mass_scale: f64,
    /// I11 I22 I33, space separated.
    pub inertia_scale: String,
    /// One per motor, space separated.
    pub thrust_scale: String,
    pub moment_scale: f64,
    /// x y z (m, body), space separated.
    pub cog_offset: String,
    pub drag_scale: f64,
    pub motor_time_constant: f64,
    pub state_delay: f64,
    pub wind_speed: f64,
    /// none, today, light, moderate, severe.
    pub turbulence: String,
    pub turbulence_seed: Option<u64>,
    /// The drawn plant's tilt margin (rad/s²) and thrust headroom (share of
    /// the hover's); empty: no operating point ([`TruthPoint`]).
    pub tilt_margin: Option<f64>,
    pub thrust_headroom: Option<f64>,
    pub outcome: DrawOutcome,
    pub held: bool,
    /// Largest and mean 3-D distance from the held position from `stats_from` (m).
    pub position_error_max: Option<f64>,
    pub position_error_mean: Option<f64>,
    /// At the end (m).
    pub position_error: Option<f64>,
    /// Largest tilt over the flight (rad).
    pub peak_tilt: f64,
    pub saturated_share: f64,
    pub steps: usize,
    /// When the flight was ended as lost (s; [`Scenario::stop_when_lost`]).
    pub stopped_at: Option<f64>,
    pub error: String,
    /// `plant_node simulate …` flying this draw again.
    pub replay: String,
}

impl DrawRow {
    /// `{1,2}`.
    pub fn fault_label(&self) -> String {
        format!(
            "{{{}}}",
            self.failed.split_whitespace().collect::<Vec<_>>().join(",")
        )
    }
    /// Kept: the drawn plant has an operating point with margin.
    pub fn kept(&self) -> bool {
        self.outcome != DrawOutcome::NoMargin
    }
    /// How bad the draw went, for the worst of a set: not held first, then
    /// the largest position error (none: as bad as it gets).
    fn badness(&self) -> (bool, f64) {
        (!self.held, self.position_error_max.unwrap_or(f64::INFINITY))
    }
}

fn joined(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn tilt(theta: f64, phi: f64) -> f64 {
    (theta.cos() * phi.cos()).clamp(-1.0, 1.0).acos()
}

/// Draw, check the margin and fly one flight of the map. Never fails: what
/// goes wrong is the outcome with its reason.
pub fn fly(flight: &UncertainFlight, total: usize, cfg: &UncertaintyConfig) -> DrawRow {
    let d = cfg.uncertainty.draw(
        &flight.frame,
        &flight.fault_set,
        cfg.seed,
        flight.draw,
        &cfg.disturbances,
        cfg.sweep.step,
    );
    let m = &d.mismatch;
    let thrust: Vec<f64> = (0..flight.frame.motors())
        .map(|j| m.thrust_scale.get(j).copied().unwrap_or(1.0))
        .collect();
    let mut row = DrawRow {
        flight: flight.index,
        flights: total,
        frame: flight.frame.label(),
        spin_pattern: flight.frame.spin_pattern().to_string(),
        failed: flight
            .fault_set
            .failed_motors()
            .iter()
            .map(|m| m.to_string())
            .collect::<Vec<_>>()
            .join(" "),
        draw: flight.draw,
        seed: cfg.seed,
        class: Class::NoLaw,
        disturbance: d.disturbance,
        mass_scale: m.mass_scale,
        inertia_scale: joined(&m.inertia_scale),
        thrust_scale: joined(&thrust),
        moment_scale: m.moment_scale,
        cog_offset: joined(&m.cog_offset),
        drag_scale: m.drag_scale,
        motor_time_constant: d
            .motor_time_constant
            .unwrap_or(flight.frame.params().motor_time_constant),
        state_delay: d.state_delay,
        wind_speed: d.wind[0].hypot(d.wind[1]),
        turbulence: d.turbulence.label().to_string(),
        turbulence_seed: d.turbulence_seed,
        tilt_margin: None,
        thrust_headroom: None,
        outcome: DrawOutcome::NoMargin,
        held: false,
        position_error_max: None,
        position_error_mean: None,
        position_error: None,
        peak_tilt: 0.0,
        saturated_share: 0.0,
        steps: 0,
        stopped_at: None,
        error: String::new(),
        replay: replay(flight, &d, cfg),
    };
    let nominal = sweep::Flight {
        index: flight.index,
        frame: flight.frame.clone(),
        fault_set: flight.fault_set,
        disturbance: d.disturbance,
        partial: PartialFaults::none(),
    };
    // how the nominal vehicle is flown (the controller's verdict)
    row.class = sweep::verdict(&nominal, &cfg.sweep).1;
    match truth_point(&flight.frame, &flight.fault_set, &d) {
        Ok(tp) => {
            row.tilt_margin = tp.tilt_margin;
            row.thrust_headroom = tp.thrust_headroom;
            if !tp.keeps_margin(row.class == Class::Spin) {
                return row;
            }
        }
        Err(e) => {
            row.outcome = DrawOutcome::Lost;
            row.error = e.to_string();
            return row;
        }
    }
    let sc = match scenario(flight, &d, cfg) {
        Ok(sc) => sc,
        Err(e) => {
            row.outcome = DrawOutcome::Lost;
            row.error = e.to_string();
            return row;
        }
    };
    let mut peak: f64 = 0.0;
    let mut last_t = 0.0;
    let mut steps = 0usize;
    let result = run(&sc, |s| {
        let x = s.plant.state_vector();
        peak = peak.max(tilt(x[1], x[2]));
        last_t = s.t;
        steps += 1;
    });
    row.peak_tilt = peak;
    let r = match result {
        Ok(r) => r,
        Err(e) => {
            row.outcome = DrawOutcome::Lost;
            row.steps = steps.saturating_sub(1);
            row.error = format!("t = {last_t:.3} s: {e}");
            return row;
        }
    };
    row.class = sweep::class_of(&r);
    row.steps = r.steps;
    row.stopped_at = r.stopped.as_ref().map(|s| s.0);
    row.saturated_share = if r.steps > 0 {
        r.saturated_steps as f64 / r.steps as f64
    } else {
        0.0
    };
    row.position_error_max = r.position_error_max;
    row.position_error_mean = r.position_error_mean;
    row.position_error = r.position_error;
    row.error = r
        .stabilizer_error
        .clone()
        .or(r.position_hold_error.clone())
        .unwrap_or_default();
    let touched = r.touchdown.is_some() || r.on_ground;
    row.outcome =
        if r.allocation.fault_type == FaultType::Infeasible || r.stabilizer_error.is_some() {
            DrawOutcome::Lost
        } else if touched && r.landing_started.is_some() {
            DrawOutcome::Landing
        } else if touched {
            DrawOutcome::Crashed
        } else if r.landing_started.is_some() {
            DrawOutcome::Landing
        } else if r.position_hold && r.position_error_max.is_some_and(|e| e <= cfg.hold_radius) {
            DrawOutcome::Held
        } else {
            DrawOutcome::Drifted
        };
    row.held = row.outcome == DrawOutcome::Held;
    row
}

/// One fault set over its draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetSummary {
    pub frame: String,
    /// `{1,2}`.
    pub fault_set: String,
    /// The certain-model map's class.
    pub class: Class,
    pub draws: usize,
    /// Draws whose plant has an operating point with margin.
    pub with_margin: usize,
    pub held: usize,
    /// held / with_margin (empty when no draw kept margin).
    pub share: Option<f64>,
    /// Draws per outcome, `held 58 drifted 2 …` (non-zero only).
    pub outcomes: String,
    /// The worst kept draw: its number, outcome, largest position error, replay line.
    pub worst_draw: Option<usize>,
    pub worst_outcome: String,
    pub worst_position_error_max: Option<f64>,
    pub replay: String,
}

/// Per fault set, in row order: the share held among the draws that keep
/// margin, and the worst of those.
pub fn summarize_sets(rows: &[DrawRow]) -> Vec<SetSummary> {
    let mut keys: Vec<(String, String)> = Vec::new();
    for r in rows {
        let k = (r.frame.clone(), r.failed.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(frame, failed)| {
            let mine: Vec<&DrawRow> = rows
                .iter()
                .filter(|r| r.frame == frame && r.failed == failed)
                .collect();
            let kept: Vec<&&DrawRow> = mine.iter().filter(|r| r.kept()).collect();
            let held = kept.iter().filter(|r| r.held).count();
            let worst = kept
                .iter()
                .max_by(|a, b| {
                    let (x, y) = (a.badness(), b.badness());
                    x.0.cmp(&y.0).then(x.1.total_cmp(&y.1))
                })
                .copied();
            // the class of the flown draws (the nominal vehicle's, the same for all)
            let class = mine[0].class;
            let outcomes = DrawOutcome::ALL
                .iter()
                .filter_map(|&o| {
                    let n = mine.iter().filter(|r| r.outcome == o).count();
                    (n > 0).then(|| format!("{} {n}", o.name()))
                })
                .collect::<Vec<_>>()
                .join(" ");
            SetSummary {
                fault_set: mine[0].fault_label(),
                frame,
                class,
                draws: mine.len(),
                with_margin: kept.len(),
                held,
                share: (!kept.is_empty()).then(|| held as f64 / kept.len() as f64),
                outcomes,
                worst_draw: worst.map(|w| w.draw),
                worst_outcome: worst
                    .map(|w| w.outcome.name().to_string())
                    .unwrap_or_default(),
                worst_position_error_max: worst.and_then(|w| w.position_error_max),
                replay: worst.map(|w| w.replay.clone()).unwrap_or_default(),
            }
        })
        .collect()
}

/// The share a set must hold (of its draws that keep margin).
pub const ROBUST_SHARE: f64 = 0.95;

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_thesis::frame::FrameKind;

    const DOC: &str = "mass_scale: [0.9, 1.1]\ninertia_scale: [0.85, 1.15]\nthrust_scale: [0.95, 1.05]\ncog_offset: [0, 0.01]\ndrag_scale: [0.5, 2.0]\nmotor_time_constant: [0.02, 0.04]\nstate_delay: [0, 0.005]\nwind_speed: [0, 5]\nturbulence: today\n";

    #[test]
    fn the_file_is_read_and_a_bad_key_is_named() {
        let u = Uncertainty::from_yaml(DOC).unwrap();
        assert_eq!(
            u.mass_scale,
            Some(Range {
                low: 0.9,
                high: 1.1
            })
        );
        assert_eq!(
            u.cog_offset,
            Some(Range {
                low: 0.0,
                high: 0.01
            })
        );
        assert_eq!(u.turbulence, vec![TurbulenceChoice::Today]);
        let e = Uncertainty::from_yaml("mass_scal: [0.9, 1.1]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mass_scal"), "{e}");
        let e = Uncertainty::from_yaml("drag_scale: [2, 1]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("drag_scale"), "{e}");
        let e = Uncertainty::from_yaml("turbulence: stormy\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("turbulence"), "{e}");
        let e = Uncertainty::from_yaml("wind_speed: [0, 1, 2]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wind_speed"), "{e}");
    }

    #[test]
    fn draws_are_seeded_within_their_ranges_and_per_motor() {
        let u = Uncertainty::from_yaml(DOC).unwrap();
        let frame = Frame::physical(FrameKind::Hexa);
        let f = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
        let d = |k| u.draw(&frame, &f, 7, k, &Disturbance::ALL, 1e-3);
        assert_eq!(d(3), d(3));
        assert_ne!(d(3), d(4));
        assert_ne!(
            d(3),
            u.draw(&frame, &f, 8, 3, &Disturbance::ALL, 1e-3),
            "another seed"
        );
        for k in 0..200 {
            let x = d(k);
            let m = &x.mismatch;
            assert!((0.9..=1.1).contains(&m.mass_scale));
            assert_eq!(m.thrust_scale.len(), 6);
            assert!(m.thrust_scale.iter().all(|s| (0.95..=1.05).contains(s)));
            let r = m.cog_offset.iter().map(|c| c * c).sum::<f64>().sqrt();
            assert!(r <= 0.01, "{r}");
            assert!(m.validate(&frame).is_ok());
            let delay_steps = x.state_delay / 1e-3;
            assert!((delay_steps - delay_steps.round()).abs() < 1e-6 && x.state_delay <= 0.005);
            let w = x.wind[0].hypot(x.wind[1]);
            assert!(w <= 5.0 + 1e-3);
            assert!(x.turbulence_seed.is_some());
        }
        // the motors differ from each other
        let m = d(0).mismatch;
        assert!(m.thrust_scale.windows(2).any(|w| w[0] != w[1]));
    }

    fn nominal() -> Draw {
        Draw {
            mismatch: Mismatch::default(),
            motor_time_constant: None,
            state_delay: 0.0,
            wind: [0.0; 3],
            turbulence: TurbulenceChoice::None,
            turbulence_seed: None,
            disturbance: Disturbance::PitchUp,
        }
    }

    #[test]
    fn a_heavier_plant_leaves_a_thin_headroom_without_margin() {
        let frame = Frame::physical(FrameKind::Octo);
        // the spinning bicopter of motors 3 and 7: 4 % below u_max, no tilt
        // margin (its spin takes the tilt back)
        let f = FaultSet::new(FrameKind::Octo, &[1, 2, 4, 5, 6, 8]).unwrap();
        let tp = truth_point(&frame, &f, &nominal()).unwrap();
        let h = tp.thrust_headroom.unwrap();
        assert!(h > 0.03 && h < 0.06, "{tp:?}");
        assert!(tp.keeps_margin(true) && !tp.keeps_margin(false), "{tp:?}");
        let mut heavy = nominal();
        heavy.mismatch.mass_scale = 1.1;
        let tp = truth_point(&frame, &f, &heavy).unwrap();
        assert!(!tp.keeps_margin(true), "{tp:?}");
        // 5 m/s of wind asks more thrust of it than still air
        let mut windy = nominal();
        windy.wind = [5.0, 0.0, 0.0];
        let hw = truth_point(&frame, &f, &windy)
            .unwrap()
            .thrust_headroom
            .unwrap();
        assert!(hw < h, "{hw} vs {h}");
        // hexa {1}: margin and headroom; an adjacent pair (it lands in the
        // certain-model map) has a point but no tilt margin
        let hexa = Frame::physical(FrameKind::Hexa);
        let one = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
        assert!(truth_point(&hexa, &one, &nominal())
            .unwrap()
            .keeps_margin(false));
        let pair = FaultSet::new(FrameKind::Hexa, &[1, 2]).unwrap();
        let tp = truth_point(&hexa, &pair, &nominal()).unwrap();
        assert!(
            tp.tilt_margin.is_some() && !tp.keeps_margin(false),
            "{tp:?}"
        );
        // motors giving 20 % of their thrust: no hover within the limits
        let mut weak = nominal();
        weak.mismatch.thrust_scale = vec![0.2; 6];
        assert_eq!(truth_point(&hexa, &one, &weak).unwrap().tilt_margin, None);
    }
}
