//! Frames: quad, hexa, octo with the parameters of Tables 5.1–5.3 and the
//! matrices `S_rot`, `S_tra` exactly as printed in (3.32)–(3.41).
//!
//! Matrices are stored with 8 columns (the octo's count); a frame with fewer
//! motors leaves the trailing columns zero, so every hot-path product is the
//! same fixed-size operation.

use nalgebra::{SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::aero::RotorDrag;
use crate::error::ModelError;

/// The largest motor count a frame has (octo, p = 4).
pub const MAX_MOTORS: usize = 8;

/// A 3 × 8 matrix: `S_rot` or `S_tra` padded to eight columns.
pub type Mat3x8 = SMatrix<f64, 3, MAX_MOTORS>;
/// A vector of motor inputs `u = (ω1², …, ω2p²)` in rpm², padded to eight entries.
pub type MotorVector = SVector<f64, MAX_MOTORS>;

/// The standard symmetric frames of §3.2 (Figures 3.1–3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameKind {
    /// p = 2, four motors.
    Quad,
    /// p = 3, six motors.
    Hexa,
    /// p = 4, eight motors.
    Octo,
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
        }
    }

    /// The name used on the command line and in messages.
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Quad => "quad",
            FrameKind::Hexa => "hexa",
            FrameKind::Octo => "octo",
        }
    }

    /// The largest number of failures the thesis admits (n ≤ 2p − 2; hexa n ≤ 3, §4.2 Note).
    pub fn max_failures_in_thesis(self) -> usize {
        match self {
            FrameKind::Quad => 2,
            FrameKind::Hexa => 3,
            FrameKind::Octo => 6,
        }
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
        f.write_str(self.name())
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

impl FrameParams {
    /// The printed parameters of Table 5.1 (quad), 5.2 (hexa) or 5.3 (octo).
    pub fn thesis(kind: FrameKind) -> Self {
        let (mass, inertia) = match kind {
            FrameKind::Quad => (1.656, [0.01982, 0.01954, 0.03221]),
            FrameKind::Hexa => (2.0, [0.02973, 0.02931, 0.048315]),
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
    p_mask: u8,
    motors: u8,
}

impl SpinPattern {
    /// The thesis's pattern: odd motors P, even motors N.
    pub fn alternating(kind: FrameKind) -> Self {
        let motors = kind.motors();
        SpinPattern {
            p_mask: 0x55 & (((1u16 << motors) - 1) as u8),
            motors: motors as u8,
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
                "'{letters}': give one letter P or N per motor (4, 6 or 8)"
            )));
        }
        let mut p_mask = 0u8;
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

/// A multirotor frame: its kind, parameters and the matrices `S_rot`, `S_tra`.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    kind: FrameKind,
    params: FrameParams,
    s_rot: Mat3x8,
    s_tra: Mat3x8,
}

impl Frame {
    /// The frame with the thesis's parameters (Tables 5.1–5.3).
    pub fn thesis(kind: FrameKind) -> Self {
        Self::with_params(kind, FrameParams::thesis(kind)).expect("printed parameters are valid")
    }

    /// A standard frame with custom parameters, validated.
    pub fn with_params(kind: FrameKind, params: FrameParams) -> Result<Self, ModelError> {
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
        })
    }

    /// The same frame with other motor spin directions (None = the thesis's
    /// alternating pattern); only the third row of `S_rot` changes.
    pub fn with_spin_pattern(self, pattern: Option<SpinPattern>) -> Result<Self, ModelError> {
        let params = FrameParams {
            spin_pattern: pattern,
            ..self.params
        };
        Self::with_params(self.kind, params)
    }

    /// The spin directions flown: the parameter, or the thesis's alternating PNPN….
    pub fn spin_pattern(&self) -> SpinPattern {
        self.params
            .spin_pattern
            .unwrap_or_else(|| SpinPattern::alternating(self.kind))
    }

    /// The frame's name with its spin pattern when that is not the thesis's:
    /// `hexa`, `hexa-ppnnpn` ([`parse_frame_name`] reads it back).
    pub fn label(&self) -> String {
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
    /// `S_rot2p`, (3.32), (3.35), (3.38), padded to 8 columns.
    pub fn s_rot(&self) -> &Mat3x8 {
        &self.s_rot
    }
    /// `S_tra2p`, (3.41), padded to 8 columns.
    pub fn s_tra(&self) -> &Mat3x8 {
        &self.s_tra
    }
    /// Diagonal of the inertia tensor Î.
    pub fn inertia(&self) -> Vector3<f64> {
        Vector3::from(self.params.inertia)
    }

    /// The input that hovers the intact frame: all motors equal, k_F Σu = m g.
    pub fn hover_u(&self) -> f64 {
        self.params.mass * self.params.g / (self.params.k_f * self.motors() as f64)
    }

    /// Motor geometry implied by the matrices, for drawing only (never used to
    /// build them): motor i sits at angle 180° + (i−1)·360°/2p counter-clockwise
    /// from E1, at distance ℓ; a P motor of the [`SpinPattern`] (the thesis's
    /// odd motors) spins counter-clockwise.
    pub fn motor_geometry(&self) -> Vec<MotorGeometry> {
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

/// `S_rot2p` exactly as printed: (3.32) quad, (3.35) hexa, (3.38) octo; the
/// third row from the spin pattern (the thesis's: −k_M odd, +k_M even motors).
fn s_rot(kind: FrameKind, l: f64, kf: f64, km: f64, spin: SpinPattern) -> Mat3x8 {
    let mut s = Mat3x8::zeros();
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
    };
    for j in 0..kind.motors() {
        s[(0, j)] = row1[j] * lk;
        s[(1, j)] = row2[j] * lk;
        // third row: −k_M for a P motor (the thesis's odd ones), +k_M for an N motor
        s[(2, j)] = if spin.is_p(j) { -km } else { km };
    }
    s
}

/// `S_tra2p`, (3.41): only the E3 row, k_F for every motor.
fn s_tra(kind: FrameKind, kf: f64) -> Mat3x8 {
    let mut s = Mat3x8::zeros();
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
