//! Disturbances on the plant's wrench path (beyond the thesis): the
//! external force and torque that the `disturbance` topic sets
//! ([`crate::Plant::set_wrench`], added to (3.44)–(3.45)), scheduled in time
//! so that an offline run can fly a torque impulse or a wind-like push.

use nalgebra::Vector3;

use multirotor_thesis::dynamics::{StateVector, Wrench};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::kinematics::b_matrix;

/// A wrench that acts from `start` for `duration` seconds (None: to the end).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedWrench {
    /// Simulated time it starts (s).
    pub start: f64,
    /// How long it acts (s); None: to the end of the run.
    pub duration: Option<f64>,
    /// Force (N): in the body frame, or in the world frame when `force_in_world`.
    pub force: [f64; 3],
    /// Torque (Nm), body frame.
    pub torque: [f64; 3],
    /// The force keeps its direction in the world (a wind-like push,
    /// re-expressed in the body at every step as `Bᵀ f`, B of (2.4)); false: it
    /// turns with the body, as a `disturbance` message does.
    pub force_in_world: bool,
}

impl TimedWrench {
    /// Is it acting at time `t`? (From `start`, for `duration`, half-open.)
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && self.duration.is_none_or(|d| t < self.start + d)
    }

    /// Refuse non-finite or negative times and non-finite components.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |reason: String| ModelError::InvalidParameter {
            name: "disturbance".into(),
            reason,
        };
        if !(self.start.is_finite() && self.start >= 0.0) {
            return Err(bad(format!(
                "start must be finite and ≥ 0, got {}",
                self.start
            )));
        }
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(bad(format!("duration must be positive, got {d}")));
            }
        }
        if let Some(v) = self
            .force
            .iter()
            .chain(&self.torque)
            .find(|v| !v.is_finite())
        {
            return Err(bad(format!("force and torque must be finite, got {v}")));
        }
        Ok(())
    }
}

/// The body-frame wrench of the disturbances active at `t`, for the plant in
/// state `s` (summed).
pub fn wrench_at(list: &[TimedWrench], t: f64, s: &StateVector) -> Wrench {
    let mut w = Wrench::default();
    for d in list.iter().filter(|d| d.active(t)) {
        let f = Vector3::from(d.force);
        let f = if d.force_in_world {
            b_matrix(&Vector3::new(s[0], s[1], s[2])).transpose() * f
        } else {
            f
        };
        for k in 0..3 {
            w.force[k] += f[k];
            w.torque[k] += d.torque[k];
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_world_force_keeps_its_direction_as_the_body_turns() {
        let push = TimedWrench {
            start: 1.0,
            duration: None,
            force: [1.0, 0.0, 0.0],
            torque: [0.0; 3],
            force_in_world: true,
        };
        let mut s = StateVector::zeros();
        assert_eq!(wrench_at(&[push], 0.5, &s), Wrench::default());
        // yawed by 90°: world +x is body −y
        s[0] = std::f64::consts::FRAC_PI_2;
        let w = wrench_at(&[push], 2.0, &s);
        assert!(
            w.force[0].abs() < 1e-12 && (w.force[1] + 1.0).abs() < 1e-12,
            "{w:?}"
        );
        // and back into the world it is +x again
        let world = b_matrix(&Vector3::new(s[0], s[1], s[2])) * Vector3::from(w.force);
        assert!((world - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        let body = TimedWrench {
            force_in_world: false,
            ..push
        };
        assert_eq!(wrench_at(&[body], 2.0, &s).force, [1.0, 0.0, 0.0]);
    }

    #[test]
    fn an_impulse_acts_for_its_duration_only() {
        let kick = TimedWrench {
            start: 0.5,
            duration: Some(0.02),
            force: [0.0; 3],
            torque: [0.0, 0.5, 0.0],
            force_in_world: false,
        };
        assert!(!kick.active(0.499) && kick.active(0.5) && kick.active(0.519));
        assert!(!kick.active(0.52));
        assert!(TimedWrench {
            duration: Some(0.0),
            ..kick
        }
        .validate()
        .is_err());
        assert!(TimedWrench {
            torque: [f64::NAN, 0.0, 0.0],
            ..kick
        }
        .validate()
        .is_err());
        assert!(kick.validate().is_ok());
    }
}
