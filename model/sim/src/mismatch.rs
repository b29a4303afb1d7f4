//! Model error, explicitly (beyond the thesis; docs/disturbance.md): a plant
//! whose truth differs from the vehicle the allocator, the stabilizer and
//! the detector assume.
//!
//! Every other node designs with the nominal frame (Tables 5.1–5.3 and the
//! physical model's drag and lag); the plant may fly another vehicle:
//!
//! - `mass_scale`, `inertia_scale` (I11, I22, I33), `drag_scale` (every
//!   drag coefficient, [`multirotor_thesis::aero::RotorDrag::times`]), `moment_scale`
//!   (k_M of every motor: the yaw row of `S_rot`, (3.32)–(3.38));
//! - `thrust_scale`, one per motor: motor j gives `thrust_scale[j]` times
//!   the thrust *and* the moment the model says (the same rotor turning
//!   slower than commanded, a worn propeller, a weak ESC): column j of
//!   `S_rot` and of `S_tra` scaled;
//! - `cog_offset` d (m, body frame): the centre of mass is at d from the
//!   geometric centre about which `S_rot` is written, so the body forces
//!   (thrust, drag, the disturbance's force) act at −d from it and add the
//!   torque `−d × f_b` about it. The inertia is still taken about the
//!   centre of mass as given (`m |d|²` is 1.6 % of I11 for 2 cm on the hexa;
//!   `inertia_scale` is the way to vary it).
//!
//! All 1 and 0 are the nominal vehicle: nothing changes.

use serde::{Deserialize, Serialize};

use multirotor_thesis::error::ModelError;
use multirotor_thesis::frame::{Frame, FrameParams, MotorVector};

/// How the plant's truth differs from the nominal frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    pub mass_scale: f64,
    pub inertia_scale: [f64; 3],
    /// One per motor (empty: all 1).
    pub thrust_scale: Vec<f64>,
    pub moment_scale: f64,
    /// The centre of mass from the geometric centre (m, body frame).
    pub cog_offset: [f64; 3],
    pub drag_scale: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Mismatch {
            mass_scale: 1.0,
            inertia_scale: [1.0; 3],
            thrust_scale: Vec::new(),
            moment_scale: 1.0,
            cog_offset: [0.0; 3],
            drag_scale: 1.0,
        }
    }
}

/// Largest scale factor accepted (and 1/it the smallest).
pub const MAX_SCALE: f64 = 3.0;

impl Mismatch {
    /// The nominal vehicle (nothing differs).
    pub fn is_nominal(&self) -> bool {
        self.mass_scale == 1.0
            && self.inertia_scale == [1.0; 3]
            && self.thrust_scale.iter().all(|&s| s == 1.0)
            && self.moment_scale == 1.0
            && self.cog_offset == [0.0; 3]
            && self.drag_scale == 1.0
    }

    /// Reject what no vehicle is, naming the parameter: scales finite in
    /// [1/3, 3] (drag in [0, 3]: 0 is no drag), one thrust scale per motor
    /// of `frame`, the centre of mass within half an arm of the centre.
    pub fn validate(&self, frame: &Frame) -> Result<(), ModelError> {
        let bad = |name: &str, reason: String| {
            Err(ModelError::InvalidParameter {
                name: name.into(),
                reason,
            })
        };
        let scale_ok = |v: f64| v.is_finite() && (1.0 / MAX_SCALE..=MAX_SCALE).contains(&v);
        let range = format!("in [1/{MAX_SCALE}, {MAX_SCALE}]");
        if !scale_ok(self.mass_scale) {
            return bad(
                "mass_scale",
                format!("must be {range}, got {}", self.mass_scale),
            );
        }
        if let Some(v) = self.inertia_scale.iter().find(|v| !scale_ok(**v)) {
            return bad("inertia_scale", format!("each must be {range}, got {v}"));
        }
        if !scale_ok(self.moment_scale) {
            return bad(
                "moment_scale",
                format!("must be {range}, got {}", self.moment_scale),
            );
        }
        if !(self.drag_scale.is_finite() && (0.0..=MAX_SCALE).contains(&self.drag_scale)) {
            return bad(
                "drag_scale",
                format!("must be in [0, {MAX_SCALE}], got {}", self.drag_scale),
            );
        }
        let n = frame.motors();
        if !self.thrust_scale.is_empty() && self.thrust_scale.len() != n {
            return bad(
                "thrust_scale",
                format!(
                    "give one value per motor of the {} ({n}), got {}",
                    frame.name(),
                    self.thrust_scale.len()
                ),
            );
        }
        if let Some(v) = self
            .thrust_scale
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0 && **v <= MAX_SCALE))
        {
            return bad(
                "thrust_scale",
                format!("each must be in (0, {MAX_SCALE}], got {v}"),
            );
        }
        let d = self.cog_offset;
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let arm = frame.params().arm;
        if !(r.is_finite() && r <= 0.5 * arm) {
            return bad(
                "cog_offset",
                format!(
                    "must be finite and within half an arm ({} m) of the centre, got {d:?}",
                    0.5 * arm
                ),
            );
        }
        Ok(())
    }

    /// The plant's frame: mass, inertia, k_M and drag scaled (validated).
    pub fn truth_frame(&self, frame: &Frame) -> Result<Frame, ModelError> {
        self.validate(frame)?;
        let p = frame.params();
        let params = FrameParams {
            mass: p.mass * self.mass_scale,
            inertia: [
                p.inertia[0] * self.inertia_scale[0],
                p.inertia[1] * self.inertia_scale[1],
                p.inertia[2] * self.inertia_scale[2],
            ],
            k_m: p.k_m * self.moment_scale,
            drag: p.drag.map(|d| d.times(self.drag_scale)),
            ..*p
        };
        frame.with_frame_params(params)
    }

    /// Per-motor thrust (and moment) factors, 1 where none is given.
    pub fn motor_scale(&self) -> MotorVector {
        MotorVector::from_fn(|j, _| self.thrust_scale.get(j).copied().unwrap_or(1.0))
    }

    /// The plant's dynamics for a fault set: [`Mismatch::truth_frame`] with
    /// the motor scales and the centre-of-mass offset.
    pub fn truth_dynamics(
        &self,
        frame: &Frame,
        faults: multirotor_thesis::fault::FaultSet,
    ) -> Result<multirotor_thesis::dynamics::Dynamics, ModelError> {
        let d = multirotor_thesis::dynamics::Dynamics::new(self.truth_frame(frame)?, faults)?;
        Ok(d.with_truth(self.motor_scale(), self.cog_offset))
    }

    /// The flags of `plant_node simulate` that fly this plant (empty when nominal).
    pub fn flags(&self) -> String {
        let mut f = Vec::new();
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        if self.mass_scale != 1.0 {
            f.push(format!("--mass-scale {}", self.mass_scale));
        }
        if self.inertia_scale != [1.0; 3] {
            f.push(format!("--inertia-scale {}", list(&self.inertia_scale)));
        }
        if !self.thrust_scale.iter().all(|&s| s == 1.0) {
            f.push(format!("--thrust-scale {}", list(&self.thrust_scale)));
        }
        if self.moment_scale != 1.0 {
            f.push(format!("--moment-scale {}", self.moment_scale));
        }
        if self.cog_offset != [0.0; 3] {
            f.push(format!("--cog-offset {}", list(&self.cog_offset)));
        }
        if self.drag_scale != 1.0 {
            f.push(format!("--drag-scale {}", self.drag_scale));
        }
        f.join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_thesis::frame::FrameKind;

    #[test]
    fn bad_values_are_named_and_the_default_is_nominal() {
        let f = Frame::physical(FrameKind::Hexa);
        assert!(Mismatch::default().is_nominal());
        assert!(Mismatch::default().validate(&f).is_ok());
        assert_eq!(Mismatch::default().truth_frame(&f).unwrap(), f);
        for (m, name) in [
            (
                Mismatch {
                    mass_scale: 0.0,
                    ..Default::default()
                },
                "mass_scale",
            ),
            (
                Mismatch {
                    inertia_scale: [1.0, f64::NAN, 1.0],
                    ..Default::default()
                },
                "inertia_scale",
            ),
            (
                Mismatch {
                    thrust_scale: vec![1.0; 4],
                    ..Default::default()
                },
                "thrust_scale",
            ),
            (
                Mismatch {
                    cog_offset: [0.5, 0.0, 0.0],
                    ..Default::default()
                },
                "cog_offset",
            ),
            (
                Mismatch {
                    drag_scale: -1.0,
                    ..Default::default()
                },
                "drag_scale",
            ),
        ] {
            let e = m.validate(&f).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
        let m = Mismatch {
            mass_scale: 1.15,
            cog_offset: [0.02, 0.0, 0.0],
            ..Default::default()
        };
        assert_eq!(m.flags(), "--mass-scale 1.15 --cog-offset 0.02,0,0");
        assert!((m.truth_frame(&f).unwrap().params().mass - 2.3).abs() < 1e-12);
    }
}
