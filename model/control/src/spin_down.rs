//! The failed rotors' spin-down, predicted and compensated (beyond the
//! thesis, whose failed motors stop at once, Definition 7; docs/partial_faults.md,
//! "Spin-down").
//!
//! A rotor that loses its drive is braked by its propeller's drag moment
//! alone, `I_r ω̇ = −k_M ω²` (the reaction moment of (3.32)–(3.38) in SI
//! units), so `ω(t) = ω0 / (1 + t ω0 / (τ ω_h))`: half its hover speed ω_h
//! after τ, a third after 2τ. While it turns down it still gives its column
//! of `S_rot`, `S_tra` (3.40)–(3.41) times `ω²`, which the law of the new
//! fault set (Theorem 8 for the remaining motors) does not know: for the hexa
//! adjacent pair {1, 2} the survivors 4 and 5 are what opposes the failed
//! pair's torque about the line 3–6, and the law puts them at u_min at once
//! (docs/physics.md, "An adjacent pair that fails in flight flips").
//!
//! The controller knows when it was told of the fault, what it last
//! commanded each failed motor, and the rotors' time constant it assumes
//! (which need not be the plant's). From these it predicts each failed
//! motor's input `u_j(t) = ω_j(t)²` and the accelerations they give at the
//! current state, `(ψ̈, θ̈, φ̈, r̈)` of the right-hand side (3.44)–(3.45)
//! with only those inputs (no drag: the rotor drag of a turning-down
//! rotor is small beside its thrust), and asks the law for the opposite
//! (θ̈, φ̈, r̈3) through [`Reference::accel`]: the remaining motors give
//! what the failed ones still do, the other way, and follow their decay.

use crate::feedback::Reference;
use multirotor_thesis::dynamics::{Dynamics, StateVector, Wrench};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::{Frame, MotorVector, MAX_MOTORS};

/// Below this share of the hover input a turning-down rotor is ignored.
const NEGLIGIBLE: f64 = 1e-4;
/// Above this share of the hover input the turning-down rotors shape the
/// flight ([`SpinDown::significant`]): 0.5 %, 7 % of the hover speed
/// (13 τ after a failure at hover).
pub const SIGNIFICANT: f64 = 0.005;

/// The predicted spin-down of the motors that failed at one instant.
#[derive(Debug, Clone)]
pub struct SpinDown {
    t0: f64,
    /// ω0 (rpm) of each newly failed motor, 0 for the others.
    w0: [f64; MAX_MOTORS],
    /// `1 / (τ ω_h)` (1/(rpm s)).
    rate: f64,
    u_hover: f64,
    /// The motor lag the remaining motors follow their commands with (s).
    lead: f64,
    /// The intact frame without drag: what the failed motors still give.
    model: Dynamics,
}

impl SpinDown {
    /// The motors of `newly_failed` (0-based indices of the frame), failed
    /// at `t0` while commanded `u_at_failure` (rpm²), spinning down with the
    /// assumed time constant `tau` (s). None when `tau` is 0 (they stop at
    /// once) or none of them was turning.
    pub fn new(
        frame: &Frame,
        tau: f64,
        t0: f64,
        u_at_failure: &MotorVector,
        newly_failed: &[usize],
    ) -> Result<Option<Self>, ModelError> {
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "failed_motor_time_constant".into(),
                reason: format!("must be finite and ≥ 0, got {tau}"),
            });
        }
        let mut w0 = [0.0; MAX_MOTORS];
        for &j in newly_failed.iter().filter(|&&j| j < frame.motors()) {
            let u = u_at_failure[j];
            if u.is_finite() && u > 0.0 {
                w0[j] = u.sqrt();
            }
        }
        if tau == 0.0 || w0.iter().all(|&w| w == 0.0) {
            return Ok(None);
        }
        let u_hover = frame.hover_u();
        let model = Dynamics::new(frame.clone().with_drag(None)?, FaultSet::none(frame.kind()))?;
        Ok(Some(SpinDown {
            t0,
            w0,
            rate: 1.0 / (tau * u_hover.sqrt()),
            u_hover,
            lead: frame.params().motor_time_constant,
            model,
        }))
    }

    /// The predicted inputs (rpm²) of the failed motors at `t` (0 for the others).
    pub fn inputs(&self, t: f64) -> MotorVector {
        let dt = (t - self.t0).max(0.0);
        MotorVector::from_fn(|j, _| {
            let w = self.w0[j] / (1.0 + dt * self.w0[j] * self.rate);
            w * w
        })
    }

    /// Do the failed rotors (predicted at `t`, or the measured `u` when
    /// given) still give more than [`SIGNIFICANT`] of a hover input? While
    /// they do, the remaining motors beside them are off their limits (they
    /// oppose them), and the law's authority is two-sided.
    pub fn significant(&self, t: f64, measured: Option<&MotorVector>) -> bool {
        let u = match measured {
            Some(m) => MotorVector::from_fn(|j, _| if self.w0[j] > 0.0 { m[j] } else { 0.0 }),
            None => self.inputs(t),
        };
        u.max() > SIGNIFICANT * self.u_hover
    }

    /// Do the failed rotors still give more than a negligible part of a hover input?
    pub fn active(&self, t: f64) -> bool {
        self.inputs(t).max() > NEGLIGIBLE * self.u_hover
    }

    /// What the turning-down rotors add to the right-hand side at the state
    /// `s`: `(ψ̈, θ̈, φ̈)` (rad/s²) and the world acceleration (m/s²).
    pub fn accelerations(&self, t: f64, s: &StateVector) -> ([f64; 3], [f64; 3]) {
        self.accelerations_of(&self.inputs(t), s)
    }

    /// The same for given inputs of the failed motors (rpm², others ignored).
    pub fn accelerations_of(&self, u: &MotorVector, s: &StateVector) -> ([f64; 3], [f64; 3]) {
        let u = MotorVector::from_fn(|j, _| if self.w0[j] > 0.0 { u[j].max(0.0) } else { 0.0 });
        let w = Wrench::default();
        let with = self.model.rhs(s, &u, &w);
        let without = self.model.rhs(s, &MotorVector::zeros(), &w);
        let d = with - without;
        ([d[3], d[4], d[5]], [d[9], d[10], d[11]])
    }

    /// `r` with the opposite of the turning-down rotors' θ̈, φ̈ and r̈3 added
    /// to its [`Reference::accel`], taken `lead` s ahead: the remaining
    /// motors follow their commands through the motor lag τ_m, and for a
    /// first-order lag a command τ_m ahead of a slowly varying target is
    /// where the motor is when the target gets there (`lead` = the frame's
    /// motor time constant).
    pub fn compensate(&self, t: f64, s: &StateVector, mut r: Reference) -> Reference {
        if !self.active(t) {
            return r;
        }
        let (rot, tra) = self.accelerations(t + self.lead, s);
        r.accel[0] -= rot[1];
        r.accel[1] -= rot[2];
        r.accel[2] -= tra[2];
        r
    }

    /// [`SpinDown::compensate`] from measured speeds of the failed rotors
    /// (ESC telemetry, rpm², the others ignored) instead of the predicted
    /// decay: `u_now` and, `dt` s before, `u_before`; taken `lead` s ahead
    /// along their measured rate. Needs no time constant.
    pub fn compensate_measured(
        &self,
        s: &StateVector,
        u_now: &MotorVector,
        u_before: &MotorVector,
        dt: f64,
        mut r: Reference,
    ) -> Reference {
        let ahead = if dt > 0.0 {
            MotorVector::from_fn(|j, _| {
                (u_now[j] + self.lead * (u_now[j] - u_before[j]) / dt).max(0.0)
            })
        } else {
            *u_now
        };
        if ahead.max() <= NEGLIGIBLE * self.u_hover {
            return r;
        }
        let (rot, tra) = self.accelerations_of(&ahead, s);
        r.accel[0] -= rot[1];
        r.accel[1] -= rot[2];
        r.accel[2] -= tra[2];
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_thesis::dynamics::State;
    use multirotor_thesis::frame::FrameKind;

    #[test]
    fn the_prediction_halves_the_hover_speed_in_tau_and_gives_the_failed_columns() {
        let frame = Frame::physical(FrameKind::Hexa);
        let h = frame.hover_u();
        let u = MotorVector::repeat(h);
        let s = SpinDown::new(&frame, 0.15, 1.0, &u, &[0, 1])
            .unwrap()
            .unwrap();
        assert!((s.inputs(1.15)[0] / h - 0.25).abs() < 1e-12);
        assert_eq!(s.inputs(1.15)[2], 0.0);
        assert!(s.active(1.5) && !s.active(1000.0));
        // at hover the two failed motors' thrust lifts, their torques tilt
        let x = State::at_rest([0.0; 3], [0.0, 0.0, 5.0]).to_vector();
        let (rot, tra) = s.accelerations(1.0, &x);
        let weight_share = 2.0 / 6.0 * frame.params().g;
        assert!(
            (tra[2] - weight_share).abs() < 1e-9 * weight_share,
            "{tra:?}"
        );
        assert!(rot[1].abs() + rot[2].abs() > 1.0, "{rot:?}");
        // compensated a motor lag ahead: the decay at t + τ_m
        let lead = frame.params().motor_time_constant;
        assert!(lead > 0.0);
        let r = s.compensate(1.0, &x, Reference::default());
        let (rot_ahead, tra_ahead) = s.accelerations(1.0 + lead, &x);
        assert!((r.accel[2] + tra_ahead[2]).abs() < 1e-12);
        assert!((r.accel[0] + rot_ahead[1]).abs() < 1e-12);
        assert!(tra_ahead[2] < tra[2]);
        assert!(SpinDown::new(&frame, 0.0, 1.0, &u, &[0]).unwrap().is_none());
        assert!(SpinDown::new(&frame, -1.0, 1.0, &u, &[0]).is_err());
    }
}
