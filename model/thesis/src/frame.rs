//! Frames: quad, hexa, octo with the parameters of Tables 5.1–5.3 and the
//! matrices `S_rot`, `S_tra` exactly as printed in (3.32)–(3.41).
//!
//! Beyond the thesis, a frame may be any vehicle of up to [`MAX_MOTORS`]
//! rotors described by each rotor's position, thrust axis and spin direction
//! ([`FrameKind::Custom`], [`crate::vehicle`], docs/vehicle.md): its
//! matrices are derived from that geometry, `S_rot` column j =
//! `r_j × k_F a_j ∓ k_M a_j` and `S_tra` column j = `k_F a_j`, which is what
//! (3.32)–(3.41) are for the thesis's frames (a test checks it to 1e-15).
//!
//! Matrices are stored with [`MAX_MOTORS`] columns; a frame with fewer
//! motors leaves the trailing columns zero, so every hot-path product is the
//! same fixed-size operation.

use nalgebra::{SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::aero::RotorDrag;
use crate::error::ModelError;

/// The largest motor count a vehicle may have (the thesis's largest, the
/// octo, has 8; a vehicle file up to 12).
pub const MAX_MOTORS: usize = 12;

/// A 3 × [`MAX_MOTORS`] matrix: `S_rot` or `S_tra` padded with zero columns.
pub type Mat3xN = SMatrix<f64, 3, MAX_MOTORS>;
/// A vector of motor inputs `u = (ω1², …, ω2p²)` in rpm², padded to [`MAX_MOTORS`] entries.
pub type MotorVector = SVector<f64, MAX_MOTORS>;

/// The standard symmetric frames of §3.2 (Figures 3.1–3.3), and any other
/// vehicle by its motor count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameKind {
    /// p = 2, four motors.
    Quad,
    /// p = 3, six motors.
    Hexa,
    /// p = 4, eight motors.
    Octo,
    /// A vehicle described by its rotors ([`crate::vehicle`]) with this many
    /// motors (2..=[`MAX_MOTORS`]): the thesis's Q rule (5.1)–(5.2) does not
    /// apply to it; the general method does ([`crate::allocation::Method::General`]).
    Custom(u8),
}

impl FrameKind {
    /// All frames, in thesis order.
    pub const ALL: [FrameKind; 3] = [FrameKind::Quad, FrameKind::Hexa, FrameKind::Octo];

    /// The number of motors 2p.
    pub fn motors(self) -> usize {
        match self {
            FrameKind::Quad => 4,
            FrameKind::Hexa => 6,
            FrameKind::Octo => 8,
            FrameKind::Custom(n) => n as usize,
        }
    }

    /// The name used on the command line and in messages (`vehicle` for a
    /// described one: its own name is [`Frame::label`]).
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Quad => "quad",
            FrameKind::Hexa => "hexa",
            FrameKind::Octo => "octo",
            FrameKind::Custom(_) => "vehicle",
        }
    }

    /// The largest number of failures the thesis admits (n ≤ 2p − 2; hexa n ≤ 3,
    /// §4.2 Note); for a described vehicle the general bound n ≤ motors − 2.
    pub fn max_failures_in_thesis(self) -> usize {
        match self {
            FrameKind::Quad => 2,
            FrameKind::Hexa => 3,
            FrameKind::Octo => 6,
            FrameKind::Custom(n) => (n as usize).saturating_sub(2),
        }
    }

    /// One of the thesis's three frames (its printed matrices and Q rule apply)?
    pub fn is_thesis(self) -> bool {
        !matches!(self, FrameKind::Custom(_))
    }
}

impl std::str::FromStr for FrameKind {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "quad" | "quadrotor" | "4" => Ok(FrameKind::Quad),
            "hexa" | "hexarotor" | "6" => Ok(FrameKind::Hexa),
            "octo" | "octorotor" | "8" => Ok(FrameKind::Octo),
            other => Err(ModelError::InvalidParameter {
                name: "frame".into(),
                reason: format!("unknown frame '{other}' (expected quad, hexa or octo)"),
            }),
        }
    }
}

impl std::fmt::Display for FrameKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameKind::Custom(n) => write!(f, "{n}-rotor vehicle"),
            _ => f.write_str(self.name()),
        }
    }
}

/// Physical parameters (Tables 5.1–5.3) and motor limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameParams {
    /// Total mass m (kg).
    pub mass: f64,
    /// Principal moments of inertia I11, I22, I33 (kg m²).
    pub inertia: [f64; 3],
    /// Distance ℓ from the geometric centre to each motor (m).
    pub arm: f64,
    /// Thrust coefficient k_F (N/rpm²), (3.30).
    pub k_f: f64,
    /// Moment coefficient k_M (Nm/rpm²), (3.31).
    pub k_m: f64,
    /// Gravitational acceleration g (m/s²).
    #[serde(default = "default_g")]
    pub g: f64,
    /// Smallest motor input u_min (rpm²); 0 = a motor cannot turn backwards.
    #[serde(default)]
    pub u_min: f64,
    /// Largest motor input u_max (rpm²); default 10000² rpm².
    #[serde(default = "default_u_max")]
    pub u_max: f64,
    /// First-order motor lag time constant (s); 0 = instantaneous, as in the thesis.
    #[serde(default)]
    pub motor_time_constant: f64,
    /// Rotor and body drag (beyond the thesis, [`crate::aero`]); None = the
    /// thesis's drag-free model.
    #[serde(default)]
    pub drag: Option<RotorDrag>,
    /// The motors' spin directions (beyond the thesis); None = the thesis's
    /// alternating PNPN… ([`SpinPattern`]).
    #[serde(default)]
    pub spin_pattern: Option<SpinPattern>,
}

fn default_g() -> f64 {
    G
}
fn default_u_max() -> f64 {
    DEFAULT_U_MAX
}

/// Gravitational acceleration used throughout the thesis (m/s²).
pub const G: f64 = 9.80665;
/// Default largest motor input: (10000 rpm)².
pub const DEFAULT_U_MAX: f64 = 1.0e8;
/// k_F of Tables 5.1–5.3 (N/rpm²).
pub const K_F: f64 = 1.79e-7;
/// k_M of Tables 5.1–5.3 (Nm/rpm²).
pub const K_M: f64 = 4.38e-9;
/// ℓ of Tables 5.1–5.3 (m).
pub const ARM: f64 = 0.365;
/// Motor time constant of the physical model (s): the first-order lag of the
/// rotor speed. PX4's and RotorS's Gazebo models (Furrer, Burri, Achtelik,
/// Siegwart, "RotorS — a modular Gazebo MAV simulator framework", in *Robot
/// Operating System (ROS)*, Springer 2016; the 1.5 kg iris) use 12.5 ms up and
/// 25 ms down; the thesis's rotors are larger (R ≈ 0.13 m, docs/physics.md),
/// so 30 ms. 0 = instantaneous, as in the thesis.
pub const PHYSICAL_MOTOR_TIME_CONSTANT: f64 = 0.03;

/// Here rather than in [`crate::aero`], which knows no frame: the drag of the
/// thesis's rotors.
impl RotorDrag {
    /// The coefficients for the thesis's rotors (k_F = 1.79e−7 N/rpm², ℓ = 0.365 m):
    /// k_d = 2.666e−4, k_z = 5.197e−4 kg/rad, c = (0.0230, 0.0230, 0.0461) N/(m/s)².
    pub fn thesis_scaled() -> Self {
        Self::scaled(K_F, ARM)
    }
}

impl FrameParams {
    /// The printed parameters of Table 5.1 (quad), 5.2 (hexa) or 5.3 (octo)
    /// (a described vehicle brings its own; asked for one, the hexa's).
    pub fn thesis(kind: FrameKind) -> Self {
        let (mass, inertia) = match kind {
            FrameKind::Quad => (1.656, [0.01982, 0.01954, 0.03221]),
            FrameKind::Hexa | FrameKind::Custom(_) => (2.0, [0.02973, 0.02931, 0.048315]),
            FrameKind::Octo => (3.5, [0.03964, 0.03908, 0.06442]),
        };
        FrameParams {
            mass,
            inertia,
            arm: ARM,
            k_f: K_F,
            k_m: K_M,
            g: G,
            u_min: 0.0,
            u_max: DEFAULT_U_MAX,
            motor_time_constant: 0.0,
            drag: None,
            spin_pattern: None,
        }
    }

    /// The physical model of the thesis's vehicle: Tables 5.1–5.3 with rotor
    /// and body drag ([`RotorDrag::thesis_scaled`]) and a 30 ms motor lag
    /// ([`PHYSICAL_MOTOR_TIME_CONSTANT`]).
    pub fn physical(kind: FrameKind) -> Self {
        FrameParams {
            motor_time_constant: PHYSICAL_MOTOR_TIME_CONSTANT,
            drag: Some(RotorDrag::thesis_scaled()),
            ..Self::thesis(kind)
        }
    }

    /// Check every parameter up front, naming the one that is wrong.
    pub fn validate(&self) -> Result<(), ModelError> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ModelError::InvalidParameter {
                    name: name.into(),
                    reason: format!("must be a positive finite number, got {v}"),
                })
            }
        };
        positive("mass", self.mass)?;
        positive("inertia[0] (I11)", self.inertia[0])?;
        positive("inertia[1] (I22)", self.inertia[1])?;
        positive("inertia[2] (I33)", self.inertia[2])?;
        positive("arm", self.arm)?;
        positive("k_f", self.k_f)?;
        positive("k_m", self.k_m)?;
        if !(self.g.is_finite() && self.g >= 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "g".into(),
                reason: format!("must be finite and ≥ 0, got {}", self.g),
            });
        }
        if !(self.motor_time_constant.is_finite() && self.motor_time_constant >= 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "motor_time_constant".into(),
                reason: format!("must be finite and ≥ 0, got {}", self.motor_time_constant),
            });
        }
        if self.u_min.is_nan() || self.u_max.is_nan() || self.u_min >= self.u_max {
            return Err(ModelError::InvalidParameter {
                name: "u_min/u_max".into(),
                reason: format!(
                    "need u_min < u_max, got u_min = {}, u_max = {}",
                    self.u_min, self.u_max
                ),
            });
        }
        if let Some(d) = &self.drag {
            d.validate()?;
        }
        if self.u_max <= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "u_max".into(),
                reason: format!("must be positive, got {}", self.u_max),
            });
        }
        Ok(())
    }
}

/// The spin direction of every motor, in motor order (motor 1 first): `P`
/// turns like the thesis's motor 1 (counter-clockwise seen from above, its drag
/// moment on the body −k_M u: the third row of (3.32), (3.35), (3.38)), `N` the
/// other way. The thesis's frames alternate: PNPN, PNPNPN, PNPNPNPN. Beyond the
/// thesis, PPNNPN is the hexa that G.-X. Du, Q. Quan, B. Yang and K.-Y. Cai
/// found to stay controllable after more failures ("Controllability analysis
/// for multirotor helicopter rotor degradation and failure", Journal of
/// Guidance, Control, and Dynamics 38(5), 2015; arXiv:1403.5986), which
/// ArduPilot ships as its "fault tolerant hex" motor mix (docs/sweep.md).
/// Written as a string of P and N (case-insensitive), one letter per motor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct SpinPattern {
    /// Bit j set: motor j+1 is a P motor.
    p_mask: u16,
    motors: u8,
}

impl SpinPattern {
    /// The thesis's pattern: odd motors P, even motors N.
    pub fn alternating(kind: FrameKind) -> Self {
        let motors = kind.motors();
        SpinPattern {
            p_mask: 0x5555 & ((1u16 << motors) - 1),
            motors: motors as u8,
        }
    }

    /// The pattern of a described vehicle: `p[j]` true for a P motor.
    pub fn from_directions(p: &[bool]) -> Self {
        let mut p_mask = 0u16;
        for (j, &is_p) in p.iter().enumerate().take(MAX_MOTORS) {
            if is_p {
                p_mask |= 1 << j;
            }
        }
        SpinPattern {
            p_mask,
            motors: p.len().min(MAX_MOTORS) as u8,
        }
    }

    /// Is motor j+1 (0-based `j`) a P motor?
    pub fn is_p(&self, j: usize) -> bool {
        j < MAX_MOTORS && self.p_mask & (1 << j) != 0
    }

    /// Number of motors the pattern is written for.
    pub fn motors(&self) -> usize {
        self.motors as usize
    }

    /// Refuse a pattern written for another motor count.
    pub fn check_frame(&self, kind: FrameKind) -> Result<(), ModelError> {
        if self.motors() == kind.motors() {
            Ok(())
        } else {
            Err(ModelError::InvalidParameter {
                name: "spin_pattern".into(),
                reason: format!(
                    "{self} has {} letters, the {kind} has {} motors",
                    self.motors(),
                    kind.motors()
                ),
            })
        }
    }
}

impl std::str::FromStr for SpinPattern {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let letters = s.trim();
        let bad = |why: String| ModelError::InvalidParameter {
            name: "spin_pattern".into(),
            reason: why,
        };
        if !(2..=MAX_MOTORS).contains(&letters.chars().count()) {
            return Err(bad(format!(
                "'{letters}': give one letter P or N per motor (4, 6 or 8 for the thesis's frames)"
            )));
        }
        let mut p_mask = 0u16;
        for (j, c) in letters.chars().enumerate() {
            match c.to_ascii_uppercase() {
                'P' => p_mask |= 1 << j,
                'N' => {}
                other => {
                    return Err(bad(format!(
                        "'{letters}': letter '{other}' is neither P nor N"
                    )))
                }
            }
        }
        let motors = letters.chars().count() as u8;
        if p_mask.count_ones() * 2 != u32::from(motors) {
            // the yaw moments of a hover with equal motors must cancel
            return Err(bad(format!(
                "'{letters}': needs as many P as N motors, got {} P of {motors}",
                p_mask.count_ones()
            )));
        }
        Ok(SpinPattern { p_mask, motors })
    }
}

impl std::fmt::Display for SpinPattern {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for j in 0..self.motors() {
            f.write_str(if self.is_p(j) { "P" } else { "N" })?;
        }
        Ok(())
    }
}

impl TryFrom<String> for SpinPattern {
    type Error = ModelError;
    fn try_from(s: String) -> Result<Self, ModelError> {
        s.parse()
    }
}
impl From<SpinPattern> for String {
    fn from(p: SpinPattern) -> String {
        p.to_string()
    }
}

/// A frame name as [`Frame::label`] writes it: `quad`, `hexa`, `octo`, or one
/// of them with a spin pattern, `hexa-ppnnpn` (None: the thesis's alternating one).
pub fn parse_frame_name(name: &str) -> Result<(FrameKind, Option<SpinPattern>), ModelError> {
    let name = name.trim();
    let (kind, pattern) = match name.split_once('-') {
        Some((k, p)) => (k, Some(p)),
        None => (name, None),
    };
    let kind: FrameKind = kind.parse()?;
    let pattern = match pattern {
        Some(p) => {
            let p: SpinPattern = p.parse()?;
            p.check_frame(kind)?;
            Some(p)
        }
        None => None,
    };
    Ok((kind, pattern))
}

/// One rotor of a described vehicle (beyond the thesis, docs/vehicle.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rotor {
    /// Hub position r (m, body frame of the thesis: E1 forward, E3 up) from
    /// the centre of mass.
    pub position: [f64; 3],
    /// Unit thrust direction a (body frame); [0, 0, 1] for the thesis's rotors.
    pub axis: [f64; 3],
    /// A P motor turns as the thesis's motor 1 (its drag moment −k_M u a).
    pub p: bool,
}

impl Rotor {
    /// Is the thrust axis body E3 (within 1e-12)?
    pub fn is_vertical(&self) -> bool {
        self.axis[0].abs() < 1e-12 && self.axis[1].abs() < 1e-12 && self.axis[2] > 0.0
    }
}

/// What a described vehicle adds to its parameters: a name and its rotors.
#[derive(Debug, Clone, PartialEq)]
struct Described {
    name: String,
    rotors: Vec<Rotor>,
    /// The description it was read from (a vehicle file's text), kept for
    /// the recorder; None when built in code.
    source: Option<String>,
}

/// A multirotor frame: its kind, parameters and the matrices `S_rot`, `S_tra`.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    kind: FrameKind,
    params: FrameParams,
    s_rot: Mat3xN,
    s_tra: Mat3xN,
    /// The rotors of a described vehicle ([`FrameKind::Custom`]); None for
    /// the thesis's frames, whose geometry is that of §3.2.
    described: Option<std::sync::Arc<Described>>,
    /// Known loss of effectiveness per motor ([`Frame::with_effectiveness`]):
    /// None = every motor as described (the thesis's frames).
    effectiveness: Option<MotorVector>,
}

impl Frame {
    /// The frame with the thesis's parameters (Tables 5.1–5.3).
    pub fn thesis(kind: FrameKind) -> Self {
        Self::with_params(kind, FrameParams::thesis(kind)).expect("printed parameters are valid")
    }

    /// A standard frame with custom parameters, validated.
    pub fn with_params(kind: FrameKind, params: FrameParams) -> Result<Self, ModelError> {
        if let FrameKind::Custom(_) = kind {
            return Err(ModelError::InvalidParameter {
                name: "frame".into(),
                reason: "a described vehicle needs its rotors (a vehicle file, Frame::from_rotors)"
                    .into(),
            });
        }
        params.validate()?;
        let spin = match params.spin_pattern {
            Some(p) => {
                p.check_frame(kind)?;
                p
            }
            None => SpinPattern::alternating(kind),
        };
        Ok(Frame {
            kind,
            params,
            s_rot: s_rot(kind, params.arm, params.k_f, params.k_m, spin),
            s_tra: s_tra(kind, params.k_f),
            described: None,
            effectiveness: None,
        })
    }

    /// A vehicle described by its rotors (motor 1 first), with one k_F, k_M
    /// and one pair of limits for every rotor in `params`; `params.arm` and
    /// `params.spin_pattern` are set from the rotors (the largest hub
    /// distance from the E3 axis; their directions). The matrices are
    /// `S_rot` column j = `r_j × k_F a_j − k_M a_j` for a P rotor (`+k_M a_j`
    /// for an N rotor) and `S_tra` column j = `k_F a_j`: for the thesis's
    /// geometry exactly (3.32)–(3.41).
    pub fn from_rotors(
        name: &str,
        params: FrameParams,
        rotors: &[Rotor],
    ) -> Result<Self, ModelError> {
        let bad = |name: String, reason: String| Err(ModelError::InvalidParameter { name, reason });
        let n = rotors.len();
        if !(2..=MAX_MOTORS).contains(&n) {
            return bad(
                "rotors".into(),
                format!("a vehicle has 2 to {MAX_MOTORS} rotors, got {n}"),
            );
        }
        let mut clean = Vec::with_capacity(n);
        for (j, r) in rotors.iter().enumerate() {
            if r.position.iter().any(|v| !v.is_finite()) {
                return bad(
                    format!("rotors[{j}].position"),
                    format!("must be three finite numbers, got {:?}", r.position),
                );
            }
            let a = Vector3::from(r.axis);
            let norm = a.norm();
            if !(norm.is_finite() && norm > 1e-9) {
                return bad(
                    format!("rotors[{j}].axis"),
                    format!("must be a finite non-zero vector, got {:?}", r.axis),
                );
            }
            if a.z / norm <= 0.0 {
                return bad(
                    format!("rotors[{j}].axis"),
                    format!("must point up (a positive E3 component), got {:?}", r.axis),
                );
            }
            let axis = if r.axis == [0.0, 0.0, 1.0] {
                r.axis
            } else {
                (a / norm).into()
            };
            for (i, earlier) in clean.iter().enumerate() {
                let e: &Rotor = earlier;
                if e.position == r.position {
                    return bad(
                        format!("rotors[{j}].position"),
                        format!(
                            "{:?} is rotor {}'s position too (coaxial rotors differ in z)",
                            r.position,
                            i + 1
                        ),
                    );
                }
            }
            clean.push(Rotor {
                position: r.position,
                axis,
                p: r.p,
            });
        }
        let arm = clean
            .iter()
            .map(|r| r.position[0].hypot(r.position[1]))
            .fold(0.0, f64::max);
        let directions: Vec<bool> = clean.iter().map(|r| r.p).collect();
        let params = FrameParams {
            arm: if arm > 0.0 { arm } else { f64::NAN },
            spin_pattern: Some(SpinPattern::from_directions(&directions)),
            ..params
        };
        if arm <= 0.0 {
            return bad(
                "rotors".into(),
                "every hub is on the E3 axis: no rotor can make a roll or pitch torque".into(),
            );
        }
        params.validate()?;
        let (s_rot, s_tra) = matrices_of(&clean, params.k_f, params.k_m);
        Ok(Frame {
            kind: FrameKind::Custom(n as u8),
            params,
            s_rot,
            s_tra,
            described: Some(std::sync::Arc::new(Described {
                name: name.to_string(),
                rotors: clean,
                source: None,
            })),
            effectiveness: None,
        })
    }

    /// The same frame with the description it was read from kept (a vehicle
    /// file's text, which the recorder stores with a bag).
    pub fn with_source(mut self, text: String) -> Self {
        if let Some(d) = &self.described {
            let mut d = (**d).clone();
            d.source = Some(text);
            self.described = Some(std::sync::Arc::new(d));
        }
        self
    }

    /// The vehicle file text this frame was read from, if any.
    pub fn source(&self) -> Option<&str> {
        self.described.as_ref().and_then(|d| d.source.as_deref())
    }

    /// Is this a vehicle described by its rotors (not one of the thesis's frames)?
    pub fn is_described(&self) -> bool {
        self.described.is_some()
    }

    /// The same frame (and geometry) with other parameters, validated: what
    /// a plant that differs from its description uses (`multirotor_sim::mismatch`).
    pub fn with_frame_params(&self, params: FrameParams) -> Result<Self, ModelError> {
        let rebuilt = match &self.described {
            None => Self::with_params(self.kind, params)?,
            Some(d) => {
                let f = Self::from_rotors(&d.name, params, &d.rotors)?;
                match &d.source {
                    Some(s) => f.with_source(s.clone()),
                    None => f,
                }
            }
        };
        match &self.effectiveness {
            Some(e) => rebuilt.with_effectiveness(e),
            None => Ok(rebuilt),
        }
    }

    /// The same frame with other motor spin directions (None = the thesis's
    /// alternating pattern); only the third row of `S_rot` changes. A
    /// described vehicle's directions are those of its rotors.
    pub fn with_spin_pattern(self, pattern: Option<SpinPattern>) -> Result<Self, ModelError> {
        if self.described.is_some() {
            if pattern.is_none() || pattern == self.params.spin_pattern {
                return Ok(self);
            }
            return Err(ModelError::InvalidParameter {
                name: "spin_pattern".into(),
                reason: format!(
                    "the vehicle '{}' gives each rotor's direction in its file; a spin pattern does not apply",
                    self.label()
                ),
            });
        }
        let params = FrameParams {
            spin_pattern: pattern,
            ..self.params
        };
        let f = Self::with_params(self.kind, params)?;
        match &self.effectiveness {
            Some(e) => f.with_effectiveness(e),
            None => Ok(f),
        }
    }

    /// The same frame with motor j giving `effectiveness[j]` of the thrust and
    /// rotor moment it is described with (beyond the thesis, which knows
    /// complete failures only; docs/partial_faults.md): column j of `S_rot`
    /// and `S_tra` (3.32)–(3.41) scaled by it. What the allocator, the
    /// stabilizer and the detector assume of a known partial fault; 1 = as
    /// described, and it replaces any earlier one. Each value must be in
    /// (0, 1] (a motor that gives nothing is failed: it belongs in the fault
    /// set); motors beyond the frame's are ignored. An effectiveness other
    /// than 1 makes the frame asymmetric, so the allocator uses its general
    /// method, not the thesis's Q rule (5.1)–(5.2).
    pub fn with_effectiveness(&self, effectiveness: &MotorVector) -> Result<Self, ModelError> {
        let n = self.motors();
        let mut eta = MotorVector::repeat(1.0);
        for j in 0..n {
            let e = effectiveness[j];
            if !(e.is_finite() && e > 0.0 && e <= 1.0) {
                return Err(ModelError::InvalidParameter {
                    name: "effectiveness".into(),
                    reason: format!(
                        "motor {}: must be in (0, 1], got {e} (a motor that gives nothing is failed: name it in failed_motors)",
                        j + 1
                    ),
                });
            }
            eta[j] = e;
        }
        let old = self.effectiveness();
        let mut out = self.clone();
        for j in 0..n {
            let k = eta[j] / old[j];
            for r in 0..3 {
                out.s_rot[(r, j)] *= k;
                out.s_tra[(r, j)] *= k;
            }
        }
        out.effectiveness = (eta != MotorVector::repeat(1.0)).then_some(eta);
        Ok(out)
    }

    /// The known effectiveness per motor ([`Frame::with_effectiveness`]); 1 for every motor when none.
    pub fn effectiveness(&self) -> MotorVector {
        self.effectiveness
            .unwrap_or_else(|| MotorVector::repeat(1.0))
    }

    /// Is some motor known to give less than described ([`Frame::with_effectiveness`])?
    pub fn is_degraded(&self) -> bool {
        self.effectiveness.is_some()
    }

    /// The spin directions flown: the parameter, or the thesis's alternating PNPN….
    pub fn spin_pattern(&self) -> SpinPattern {
        self.params
            .spin_pattern
            .unwrap_or_else(|| SpinPattern::alternating(self.kind))
    }

    /// The frame's name with its spin pattern when that is not the thesis's:
    /// `hexa`, `hexa-ppnnpn` ([`parse_frame_name`] reads it back); a
    /// described vehicle's own name.
    pub fn label(&self) -> String {
        if let Some(d) = &self.described {
            return d.name.clone();
        }
        let p = self.spin_pattern();
        if p == SpinPattern::alternating(self.kind) {
            self.kind.name().to_string()
        } else {
            format!(
                "{}-{}",
                self.kind.name(),
                p.to_string().to_ascii_lowercase()
            )
        }
    }

    /// The name messages carry (`Allocation.frame`): the kind's (`quad`,
    /// `hexa`, `octo`, whatever the spin pattern, as before vehicles) or a
    /// described vehicle's own name.
    pub fn wire_name(&self) -> String {
        match &self.described {
            Some(d) => d.name.clone(),
            None => self.kind.name().to_string(),
        }
    }

    /// A frame from a JSON file: `{"frame": "hexa", "mass": 2.0, "inertia": [..], "arm": .., "k_f": .., "k_m": .., "u_max": ..}`.
    /// Missing `g`, `u_min`, `u_max`, `motor_time_constant` take their defaults.
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        #[derive(Deserialize)]
        struct FrameFile {
            frame: FrameKind,
            #[serde(flatten)]
            params: serde_json::Value,
        }
        let file: FrameFile =
            serde_json::from_str(text).map_err(|e| ModelError::InvalidParameter {
                name: "frame file".into(),
                reason: e.to_string(),
            })?;
        let params: FrameParams =
            serde_json::from_value(file.params).map_err(|e| ModelError::InvalidParameter {
                name: "frame file".into(),
                reason: e.to_string(),
            })?;
        Self::with_params(file.frame, params)
    }

    /// Replace the motor limits, validated.
    pub fn with_limits(mut self, u_min: f64, u_max: f64) -> Result<Self, ModelError> {
        self.params.u_min = u_min;
        self.params.u_max = u_max;
        self.params.validate()?;
        Ok(self)
    }

    /// The physical model of the thesis's vehicle ([`FrameParams::physical`]).
    pub fn physical(kind: FrameKind) -> Self {
        Self::with_params(kind, FrameParams::physical(kind)).expect("physical parameters are valid")
    }

    /// Replace the drag model (None = drag-free, as the thesis), validated.
    pub fn with_drag(mut self, drag: Option<RotorDrag>) -> Result<Self, ModelError> {
        self.params.drag = drag;
        self.params.validate()?;
        Ok(self)
    }

    /// Replace the motor time constant (s), validated.
    pub fn with_motor_time_constant(mut self, tau: f64) -> Result<Self, ModelError> {
        self.params.motor_time_constant = tau;
        self.params.validate()?;
        Ok(self)
    }

    pub fn kind(&self) -> FrameKind {
        self.kind
    }
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }
    /// Number of motors 2p.
    pub fn motors(&self) -> usize {
        self.kind.motors()
    }
    pub fn params(&self) -> &FrameParams {
        &self.params
    }
    /// `S_rot2p`, (3.32), (3.35), (3.38), padded to [`MAX_MOTORS`] columns.
    pub fn s_rot(&self) -> &Mat3xN {
        &self.s_rot
    }
    /// `S_tra2p`, (3.41), padded to [`MAX_MOTORS`] columns.
    pub fn s_tra(&self) -> &Mat3xN {
        &self.s_tra
    }
    /// Diagonal of the inertia tensor Î.
    pub fn inertia(&self) -> Vector3<f64> {
        Vector3::from(self.params.inertia)
    }
    /// Is some rotor's thrust axis off body E3 (a described vehicle with tilted rotors)?
    pub fn has_tilted_rotors(&self) -> bool {
        self.described
            .as_ref()
            .is_some_and(|d| d.rotors.iter().any(|r| !r.is_vertical()))
    }

    /// The input that hovers the intact frame: all motors equal, k_F Σu = m g
    /// (the E3 components of tilted thrust axes for a described vehicle).
    pub fn hover_u(&self) -> f64 {
        let vertical = if self.described.is_some() {
            self.s_tra.row(2).sum()
        } else {
            self.params.k_f * self.motors() as f64
        };
        self.params.mass * self.params.g / vertical
    }

    /// Every rotor: a described vehicle's, or the thesis's geometry
    /// ([`Frame::motor_geometry`]) with vertical axes.
    pub fn rotors(&self) -> Vec<Rotor> {
        match &self.described {
            Some(d) => d.rotors.clone(),
            None => self
                .motor_geometry()
                .iter()
                .map(|m| Rotor {
                    position: m.position,
                    axis: [0.0, 0.0, 1.0],
                    p: m.counter_clockwise,
                })
                .collect(),
        }
    }

    /// Where the motors are and how they spin. For the thesis's frames the
    /// geometry implied by the matrices (never used to build them): motor i
    /// sits at angle 180° + (i−1)·360°/2p counter-clockwise from E1, at
    /// distance ℓ; a P motor of the [`SpinPattern`] (the thesis's odd motors)
    /// spins counter-clockwise. For a described vehicle its rotors.
    pub fn motor_geometry(&self) -> Vec<MotorGeometry> {
        if let Some(d) = &self.described {
            return d
                .rotors
                .iter()
                .enumerate()
                .map(|(i, r)| MotorGeometry {
                    number: i + 1,
                    angle: r.position[1]
                        .atan2(r.position[0])
                        .rem_euclid(2.0 * std::f64::consts::PI),
                    position: r.position,
                    counter_clockwise: r.p,
                })
                .collect();
        }
        let n = self.motors();
        let spin = self.spin_pattern();
        (0..n)
            .map(|i| {
                let angle = std::f64::consts::PI + i as f64 * 2.0 * std::f64::consts::PI / n as f64;
                MotorGeometry {
                    number: i + 1,
                    angle,
                    position: [
                        self.params.arm * angle.cos(),
                        self.params.arm * angle.sin(),
                        0.0,
                    ],
                    counter_clockwise: spin.is_p(i),
                }
            })
            .collect()
    }
}

/// Where a motor is and how it spins, in the body frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotorGeometry {
    /// 1-based motor number.
    pub number: usize,
    /// Angle from E1, counter-clockwise seen from above (rad).
    pub angle: f64,
    /// Position in the body frame (m).
    pub position: [f64; 3],
    /// P motors (−k_M in `S_rot`; the thesis's odd motors) spin counter-clockwise.
    pub counter_clockwise: bool,
}

/// `S_rot` and `S_tra` of rotors from their geometry: column j of `S_rot` is
/// the torque `r_j × (k_F a_j)` plus the drag moment `∓k_M a_j` (− for a P
/// rotor), column j of `S_tra` the force `k_F a_j` (per unit input u_j).
/// For the thesis's frames this is (3.32)–(3.41) (test
/// `geometry_derives_the_printed_matrices`).
pub fn matrices_of(rotors: &[Rotor], kf: f64, km: f64) -> (Mat3xN, Mat3xN) {
    let mut s_rot = Mat3xN::zeros();
    let mut s_tra = Mat3xN::zeros();
    for (j, r) in rotors.iter().enumerate().take(MAX_MOTORS) {
        let a = Vector3::from(r.axis);
        let force = a * kf;
        let torque = Vector3::from(r.position).cross(&force) + a * if r.p { -km } else { km };
        s_rot.set_column(j, &torque);
        s_tra.set_column(j, &force);
    }
    (s_rot, s_tra)
}

/// `S_rot2p` exactly as printed: (3.32) quad, (3.35) hexa, (3.38) octo; the
/// third row from the spin pattern (the thesis's: −k_M odd, +k_M even motors).
fn s_rot(kind: FrameKind, l: f64, kf: f64, km: f64, spin: SpinPattern) -> Mat3xN {
    let mut s = Mat3xN::zeros();
    let lk = l * kf;
    let (row1, row2): (&[f64], &[f64]) = match kind {
        // (3.32)
        FrameKind::Quad => (&[0.0, -1.0, 0.0, 1.0], &[1.0, 0.0, -1.0, 0.0]),
        // (3.35)
        FrameKind::Hexa => {
            const H: f64 = 0.866_025_403_784_438_6; // √3/2
            (
                &[0.0, -H, -H, 0.0, H, H],
                &[1.0, 0.5, -0.5, -1.0, -0.5, 0.5],
            )
        }
        // (3.38)
        FrameKind::Octo => {
            const R: f64 = std::f64::consts::FRAC_1_SQRT_2; // √2/2
            (
                &[0.0, -R, -1.0, -R, 0.0, R, 1.0, R],
                &[1.0, R, 0.0, -R, -1.0, -R, 0.0, R],
            )
        }
        // a described vehicle's matrices come from its rotors ([`matrices_of`])
        FrameKind::Custom(_) => (&[], &[]),
    };
    for j in 0..row1.len() {
        s[(0, j)] = row1[j] * lk;
        s[(1, j)] = row2[j] * lk;
        // third row: −k_M for a P motor (the thesis's odd ones), +k_M for an N motor
        s[(2, j)] = if spin.is_p(j) { -km } else { km };
    }
    s
}

/// `S_tra2p`, (3.41): only the E3 row, k_F for every motor.
fn s_tra(kind: FrameKind, kf: f64) -> Mat3xN {
    let mut s = Mat3xN::zeros();
    for j in 0..kind.motors() {
        s[(2, j)] = kf;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrices_are_as_printed() {
        let f = Frame::thesis(FrameKind::Hexa);
        let lk = ARM * K_F;
        assert_eq!(f.s_rot()[(0, 1)], -(3f64.sqrt() / 2.0) * lk);
        assert!((f.s_rot()[(0, 1)] + (3f64.sqrt() / 2.0) * lk).abs() < 1e-24);
        assert_eq!(f.s_rot()[(1, 3)], -lk);
        assert_eq!(f.s_rot()[(2, 4)], -K_M);
        assert_eq!(f.s_rot()[(2, 5)], K_M);
        assert_eq!(f.s_rot().column(6).norm(), 0.0);
        assert_eq!(f.s_tra().row(2).sum(), 6.0 * K_F);
    }

    #[test]
    fn geometry_reproduces_the_matrices_as_r_cross_thrust() {
        for kind in FrameKind::ALL {
            let f = Frame::thesis(kind);
            for m in f.motor_geometry() {
                let j = m.number - 1;
                let r = Vector3::from(m.position);
                let torque = r.cross(&Vector3::new(0.0, 0.0, f.params().k_f));
                assert!(
                    (torque.x - f.s_rot()[(0, j)]).abs() < 1e-20,
                    "{kind} motor {}",
                    m.number
                );
                assert!(
                    (torque.y - f.s_rot()[(1, j)]).abs() < 1e-20,
                    "{kind} motor {}",
                    m.number
                );
                assert_eq!(m.counter_clockwise, f.s_rot()[(2, j)] < 0.0);
            }
        }
    }

    #[test]
    fn geometry_derives_the_printed_matrices() {
        // (3.32)-(3.41) are r × k_F e3 ∓ k_M e3 of the §3.2 geometry: to 1e-15
        // relative, for every frame and the PPNNPN hexa
        let mut frames: Vec<Frame> = FrameKind::ALL.iter().map(|&k| Frame::thesis(k)).collect();
        frames.push(
            Frame::thesis(FrameKind::Hexa)
                .with_spin_pattern(Some("PPNNPN".parse().unwrap()))
                .unwrap(),
        );
        for f in frames {
            let p = f.params();
            let (s_rot, s_tra) = matrices_of(&f.rotors(), p.k_f, p.k_m);
            let scale = f.s_rot().amax();
            assert!((s_rot - f.s_rot()).amax() <= 1e-15 * scale, "{}", f.label());
            assert_eq!(s_tra, *f.s_tra(), "{}", f.label());
            // and the same rotors as a described vehicle fly the same matrices
            let described = Frame::from_rotors("same", *p, &f.rotors()).unwrap();
            assert_eq!(described.kind(), FrameKind::Custom(f.motors() as u8));
            assert!((described.s_rot() - f.s_rot()).amax() <= 1e-15 * scale);
            assert!((described.params().arm - p.arm).abs() <= 1e-15 * p.arm);
        }
    }

    #[test]
    fn a_tilted_coaxial_vehicle_has_lateral_thrust_and_both_torques() {
        let p = FrameParams::thesis(FrameKind::Quad);
        let t = 0.1f64;
        let rotors = [
            Rotor {
                position: [0.2, 0.0, 0.05],
                axis: [0.0, t.sin(), t.cos()],
                p: true,
            },
            Rotor {
                position: [0.2, 0.0, -0.05],
                axis: [0.0, 0.0, 1.0],
                p: false,
            },
            Rotor {
                position: [-0.2, 0.0, 0.0],
                axis: [0.0, 0.0, 1.0],
                p: true,
            },
            Rotor {
                position: [0.0, 0.2, 0.0],
                axis: [0.0, 0.0, 1.0],
                p: false,
            },
        ];
        let f = Frame::from_rotors("tilted", p, &rotors).unwrap();
        assert!(f.has_tilted_rotors());
        // S_tra column 1 is k_F a: a lateral E2 component
        assert!((f.s_tra()[(1, 0)] - p.k_f * t.sin()).abs() < 1e-20);
        assert!((f.s_tra()[(2, 0)] - p.k_f * t.cos()).abs() < 1e-20);
        // the z offset of a tilted rotor makes a roll torque r × F
        let torque = Vector3::new(0.2, 0.0, 0.05)
            .cross(&(Vector3::new(0.0, t.sin(), t.cos()) * p.k_f))
            - Vector3::new(0.0, t.sin(), t.cos()) * p.k_m;
        assert!((f.s_rot().column(0) - torque).amax() < 1e-20);
        // coaxial pair: same x, y, different z, accepted; identical positions refused
        let mut twice = rotors;
        twice[1].position = twice[0].position;
        assert!(Frame::from_rotors("bad", p, &twice).is_err());
        let mut down = rotors;
        down[2].axis = [0.0, 0.0, -1.0];
        assert!(Frame::from_rotors("bad", p, &down).is_err());
    }

    #[test]
    fn custom_frame_from_json_and_bad_values_rejected() {
        let f = Frame::from_json(
            r#"{"frame":"quad","mass":1.2,"inertia":[0.01,0.01,0.02],"arm":0.25,"k_f":2e-7,"k_m":5e-9,"u_max":9e7}"#,
        )
        .unwrap();
        assert_eq!(f.params().mass, 1.2);
        assert_eq!(f.params().u_max, 9e7);
        assert_eq!(f.params().g, G);
        let bad = Frame::from_json(
            r#"{"frame":"quad","mass":-1,"inertia":[0.01,0.01,0.02],"arm":0.25,"k_f":2e-7,"k_m":5e-9}"#,
        );
        assert!(
            matches!(bad, Err(ModelError::InvalidParameter { ref name, .. }) if name == "mass")
        );
        assert!(Frame::from_json(r#"{"frame":"tri"}"#).is_err());
        assert!(Frame::thesis(FrameKind::Quad)
            .with_limits(5.0, 1.0)
            .is_err());
    }

    #[test]
    fn the_thesis_frames_keep_their_alternating_spins() {
        for kind in FrameKind::ALL {
            let thesis = Frame::thesis(kind);
            assert_eq!(thesis.spin_pattern(), SpinPattern::alternating(kind));
            assert_eq!(thesis.label(), kind.name());
            // the printed third row: −k_M for odd motors, +k_M for even ones
            for j in 0..kind.motors() {
                let want = if j % 2 == 0 { -K_M } else { K_M };
                assert_eq!(thesis.s_rot()[(2, j)], want, "{kind} motor {}", j + 1);
            }
            // the pattern written out is the same frame, bit for bit
            let written: SpinPattern = "PN".repeat(kind.motors() / 2).parse().unwrap();
            let same = Frame::thesis(kind)
                .with_spin_pattern(Some(written))
                .unwrap();
            assert_eq!(same.s_rot(), thesis.s_rot());
            assert_eq!(same.s_tra(), thesis.s_tra());
            assert_eq!(same.label(), kind.name());
            let physical = Frame::physical(kind);
            assert_eq!(physical.s_rot(), thesis.s_rot());
        }
    }

    #[test]
    fn ppnnpn_flips_only_the_yaw_moments_of_motors_2_and_3() {
        let thesis = Frame::physical(FrameKind::Hexa);
        let (kind, p) = parse_frame_name("hexa-ppnnpn").unwrap();
        assert_eq!(kind, FrameKind::Hexa);
        let f = thesis.clone().with_spin_pattern(p).unwrap();
        assert_eq!(f.label(), "hexa-ppnnpn");
        assert_eq!(f.spin_pattern().to_string(), "PPNNPN");
        for j in 0..6 {
            for i in 0..2 {
                assert_eq!(f.s_rot()[(i, j)], thesis.s_rot()[(i, j)]);
            }
            let flipped = j == 1 || j == 2;
            let sign = if flipped { -1.0 } else { 1.0 };
            assert_eq!(
                f.s_rot()[(2, j)],
                sign * thesis.s_rot()[(2, j)],
                "motor {}",
                j + 1
            );
        }
        // an intact hover with equal inputs still has no yaw moment
        assert_eq!(f.s_rot().row(2).sum(), 0.0);
        let geometry = f.motor_geometry();
        assert!(geometry[0].counter_clockwise && geometry[1].counter_clockwise);
        assert!(!geometry[2].counter_clockwise && !geometry[3].counter_clockwise);
    }

    #[test]
    fn bad_spin_patterns_are_refused_with_the_reason() {
        for (name, why) in [
            ("hexa-ppnn", "letters"),
            ("hexa-ppppnn", "as many P as N"),
            ("quad-pxnn", "neither P nor N"),
            ("tri-pn", "unknown frame"),
        ] {
            let e = parse_frame_name(name).unwrap_err().to_string();
            assert!(e.contains(why), "{name}: {e}");
        }
        let pattern: SpinPattern = "PPNN".parse().unwrap();
        assert!(Frame::thesis(FrameKind::Hexa)
            .with_spin_pattern(Some(pattern))
            .is_err());
        // a frame file can carry the pattern
        let f = Frame::from_json(
            r#"{"frame":"hexa","mass":2.0,"inertia":[0.03,0.03,0.05],"arm":0.365,"k_f":1.79e-7,"k_m":4.38e-9,"spin_pattern":"ppnnpn"}"#,
        )
        .unwrap();
        assert_eq!(f.label(), "hexa-ppnnpn");
    }
}
