//! Disturbance rejection (beyond the thesis; docs/disturbance.md): a
//! disturbance observer on the translation and on the tilt, whose estimate
//! the position loop and the law take off their commands, so that a steady
//! wind, a heavier vehicle, a weaker motor or an offset centre of mass leave
//! no steady error.
//!
//! Theorem 8's law `δu = −K δX` is a proportional-derivative law on each
//! axis: a constant force or torque the model does not know leaves a steady
//! error (a 2 cm centre-of-mass offset tilts the hexa 0.065 rad with the
//! default poles; 5 m/s of wind pushes it metres downwind). Integral action
//! removes it. It is given here as a first-order disturbance observer
//! [CYG16] per channel: with `v` a measured rate (the world velocity ṙ, or
//! θ̇, φ̇) and `a_model` the acceleration the controller's model predicts
//! for the command it sent,
//!
//! `ż = a_model + d̂`, `d̂ = L (v − z)`,
//!
//! so that `d̂` follows the unmodelled acceleration `d` through
//! `L/(s + L)`: a first-order lag of bandwidth `L` (rad/s), independent of
//! the loop's own poles. The compensation `−d̂` is added to the command:
//! the position loop takes it off its thrust vector
//! ([`crate::position::PositionLoop::tilt_reference_rejecting`]), and the
//! law adds the `δu` that gives `−d̂` in θ̈, φ̈ and r̈3
//! ([`crate::feedback::Reference::accel`]). It equals an integral of the
//! error through the loop (integral action) with the integrator's gain set by
//! `L`.
//!
//! - `a_model` is the controller's model alone: the nominal right-hand side
//!   (3.44)–(3.45) ((4.31)–(4.32) with the failed motors) for the command
//!   sent, in still air, with the drag of the vehicle's own motion when the
//!   model has drag: the wind, a wrong mass, inertia or thrust, a centre of
//!   mass off the centre are what `d̂` finds. Its drag is in the model so
//!   that the observer does not take the damping of a fast climb away.
//! - **Anti-windup**: the prediction uses the command actually sent, after
//!   the motor limits shaped it ([`crate::feedback::Command`]): what the
//!   limits cut is not mistaken for a disturbance, so `d̂` never winds up;
//!   its use is bounded by the limits downstream (the position loop's thrust
//!   and tilt limits, the law's prioritized saturation).
//! - **Reset** on every change of mode: a new law (a new fault set or
//!   flight state), the upset recovery flying, a landing, on the ground
//!   (contact forces are no disturbance to reject), and after a gap in the
//!   states of more than [`MAX_GAP`].
//!
//! [CYG16] W.-H. Chen, J. Yang, L. Guo, S. Li, "Disturbance-observer-based
//! control and related methods — an overview," IEEE Trans. Industrial
//! Electronics 63(2), 2016, pp. 1083–1095.

use serde::{Deserialize, Serialize};

use crate::feedback::{FeedbackLaw, Reference};
use crate::position::{tilt_limit_from_margin, PositionLoop, PositionParams, Setpoint};
use multirotor_thesis::dynamics::StateVector;
use multirotor_thesis::dynamics::{Dynamics, Wrench};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::frame::MotorVector;

/// The position loop with the rejection's tilt limit: here rather than in
/// [`crate::position`], so that the position loop does not depend on the observer.
impl PositionLoop {
    /// [`PositionLoop::new`], with the tilt limit of
    /// [`tilt_limit_from_margin`] when disturbance rejection is on
    /// (`params.max_tilt` is then the floor).
    pub fn for_law(
        dynamics: &Dynamics,
        law: &FeedbackLaw,
        params: PositionParams,
        rejection: Option<&RejectionParams>,
    ) -> Result<Self, ModelError> {
        let pl = PositionLoop::new(dynamics, law, params)?;
        match rejection {
            Some(r) => pl.with_max_tilt(tilt_limit_from_margin(
                law,
                r.tilt_margin_kept,
                r.max_tilt,
                params.max_tilt,
            )),
            None => Ok(pl),
        }
    }
}

/// A gap (s) between two states beyond which the observer starts again.
pub const MAX_GAP: f64 = 0.1;

/// The observer's bandwidths and the tilt limit's rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RejectionParams {
    /// Bandwidth `L` (rad/s) of the translational observer (x, y, z).
    pub translation_bandwidth: f64,
    /// Bandwidth `L` (rad/s) of the tilt observer (θ̈, φ̈).
    pub tilt_bandwidth: f64,
    /// Share of the operating point's tilt margin kept at the largest tilt
    /// the position loop asks for ([`crate::position::tilt_limit_from_margin`]).
    pub tilt_margin_kept: f64,
    /// The largest tilt (rad) whatever the margin: below the upset
    /// recovery's 0.6 rad ([`crate::recovery::RecoveryBounds`]), where
    /// PX4's `MPC_TILTMAX_AIR` is 45°.
    pub max_tilt: f64,
}

impl Default for RejectionParams {
    /// Translation 6 rad/s (above the position loop's poles, below the
    /// attitude poles), tilt 10 rad/s (the slow attitude pole: the spinning
    /// quad {2} with a centre-of-mass offset needs it, 3 rad/s lets it tip
    /// into an upset); docs/disturbance.md gives the figures that chose them.
    /// The tilt limit keeps half the margin, at most 0.45 rad.
    fn default() -> Self {
        RejectionParams {
            translation_bandwidth: 6.0,
            tilt_bandwidth: 10.0,
            tilt_margin_kept: 0.5,
            max_tilt: 0.45,
        }
    }
}

impl RejectionParams {
    /// Reject what the observer cannot use, naming the parameter.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name: &str, reason: String| {
            Err(ModelError::InvalidParameter {
                name: name.into(),
                reason,
            })
        };
        for (name, v) in [
            ("translation_bandwidth", self.translation_bandwidth),
            ("tilt_bandwidth", self.tilt_bandwidth),
        ] {
            // beyond ~the attitude poles the observer would fight the law
            if !(v.is_finite() && v > 0.0 && v <= 20.0) {
                return bad(name, format!("must be in (0, 20] rad/s, got {v}"));
            }
        }
        if !(self.tilt_margin_kept.is_finite()
            && self.tilt_margin_kept > 0.0
            && self.tilt_margin_kept <= 1.0)
        {
            return bad(
                "tilt_margin_kept",
                format!("must be in (0, 1], got {}", self.tilt_margin_kept),
            );
        }
        if !(self.max_tilt.is_finite() && self.max_tilt > 0.0 && self.max_tilt < 0.6) {
            return bad(
                "max_tilt",
                format!(
                    "must be in (0, 0.6) rad (below the upset recovery's bound), got {}",
                    self.max_tilt
                ),
            );
        }
        Ok(())
    }
}

/// The disturbance observer of one law.
#[derive(Debug, Clone)]
pub struct DisturbanceObserver {
    params: RejectionParams,
    /// The controller's model: the nominal frame and fault set, its drag in still air.
    model: Dynamics,
    g: f64,
    /// Time of the last state, None before the first (or after a reset).
    last_t: Option<f64>,
    /// `z` of the translation (world velocity, m/s) and of θ̇, φ̇ (rad/s).
    z_v: [f64; 3],
    z_tilt: [f64; 2],
    /// The model's accelerations for the command sent after the last state.
    a_v: [f64; 3],
    a_tilt: [f64; 2],
    /// The estimates.
    d_v: [f64; 3],
    d_tilt: [f64; 2],
    /// The last world-frame thrust tilt asked for, when, and its filtered rate.
    world_tilt: Option<(f64, [f64; 2])>,
    world_tilt_rate: [f64; 2],
    /// `(θ, φ, cos θ cos φ)` of the last operating point [`DisturbanceObserver::compensate`] took.
    c_op_memo: std::cell::Cell<(f64, f64, f64)>,
}

/// Time constant (s) of the filter on the tilt reference's rate.
pub const TILT_RATE_FILTER: f64 = 0.02;

impl DisturbanceObserver {
    /// An observer for the controller's model `model` (the nominal frame
    /// and fault set; its wind is ignored: still air), estimates zero.
    pub fn new(params: RejectionParams, mut model: Dynamics) -> Self {
        // a constant wind is one of the things to find
        let _ = model.set_wind([0.0; 3]);
        DisturbanceObserver {
            params,
            g: model.frame().params().g,
            model,
            last_t: None,
            z_v: [0.0; 3],
            z_tilt: [0.0; 2],
            a_v: [0.0; 3],
            a_tilt: [0.0; 2],
            d_v: [0.0; 3],
            d_tilt: [0.0; 2],
            c_op_memo: std::cell::Cell::new((0.0, 0.0, 1.0)),
            world_tilt: None,
            world_tilt_rate: [0.0; 2],
        }
    }

    pub fn params(&self) -> &RejectionParams {
        &self.params
    }

    /// Forget everything: the next state starts the observer from zero.
    pub fn reset(&mut self) {
        self.last_t = None;
        self.z_v = [0.0; 3];
        self.z_tilt = [0.0; 2];
        self.a_v = [0.0; 3];
        self.a_tilt = [0.0; 2];
        self.d_v = [0.0; 3];
        self.d_tilt = [0.0; 2];
        self.world_tilt = None;
        self.world_tilt_rate = [0.0; 2];
    }

    /// Whether the observer has a state (not reset since).
    pub fn running(&self) -> bool {
        self.last_t.is_some()
    }

    /// Take the state at `t`: integrate `z` over the time since the last
    /// state with the model's acceleration for the command sent then, and
    /// update the estimates. The first state (or one after a gap of more
    /// than [`MAX_GAP`], or from the past) starts it with `z` at the measured rates.
    pub fn observe(&mut self, t: f64, s: &StateVector) {
        let v = [s[9], s[10], s[11]];
        let w = [s[4], s[5]];
        let dt = self.last_t.map(|t0| t - t0);
        match dt {
            Some(dt) if dt > 0.0 && dt <= MAX_GAP => {
                let (lv, lt) = (
                    self.params.translation_bandwidth,
                    self.params.tilt_bandwidth,
                );
                // z += dt (a_model + d̂); d̂ = L (v − z)
                let step = |z: &mut [f64], d: &mut [f64], a: &[f64], m: &[f64], l: f64| {
                    for (((z, d), a), m) in z.iter_mut().zip(d.iter_mut()).zip(a).zip(m) {
                        *z += dt * (a + *d);
                        *d = l * (m - *z);
                    }
                };
                step(&mut self.z_v, &mut self.d_v, &self.a_v, &v, lv);
                step(&mut self.z_tilt, &mut self.d_tilt, &self.a_tilt, &w, lt);
            }
            Some(0.0) => return,
            _ => {
                self.reset();
                self.z_v = v;
                self.z_tilt = w;
            }
        }
        if self
            .d_v
            .iter()
            .chain(self.d_tilt.iter())
            .any(|x| !x.is_finite())
        {
            self.reset();
            self.z_v = v;
            self.z_tilt = w;
        }
        self.last_t = Some(t);
    }

    /// The command `u` (rpm², as sent, after the limits) answered the last
    /// state `s`: remember the model's accelerations for it until the next
    /// (the nominal right-hand side (3.44)–(3.45) in still air: thrust along
    /// the body axis, the drag of the vehicle's own motion, the gyroscopic
    /// terms of a spin).
    pub fn sent(&mut self, s: &StateVector, u: &MotorVector) {
        let u = self.model.motor_inputs(u);
        let f = self.model.rhs(s, &u, &Wrench::default());
        self.a_v = [f[9], f[10], f[11]];
        self.a_tilt = [f[4], f[5]];
    }

    /// Accelerations the controller knows of beyond its model, added to what
    /// the model gave for the last command ([`DisturbanceObserver::sent`]):
    /// world `(ẍ, ÿ, z̈)` (m/s²) and `(θ̈, φ̈)` (rad/s²), e.g. the failed rotors
    /// still turning down ([`crate::spin_down`]), so that they are not
    /// estimated as a disturbance as well.
    pub fn add_known(&mut self, accel_v: [f64; 3], accel_tilt: [f64; 2]) {
        for (a, k) in self.a_v.iter_mut().zip(accel_v) {
            *a += k;
        }
        for (a, k) in self.a_tilt.iter_mut().zip(accel_tilt) {
            *a += k;
        }
    }

    /// The position loop's reference with the compensation: `d̂` taken off
    /// the thrust vector, and the rate of the tilt it asks for (a backward
    /// difference through a first-order filter of [`TILT_RATE_FILTER`]) given
    /// to the attitude law as a rate reference
    /// ([`PositionLoop::tilt_reference_rejecting`]).
    pub fn position_reference(
        &mut self,
        pl: &PositionLoop,
        t: f64,
        s: &StateVector,
        sp: &Setpoint,
        on_ground: bool,
    ) -> Reference {
        let tr = pl.tilt_reference_rejecting(s, sp, on_ground, self.d_v, self.world_tilt_rate);
        match self.world_tilt {
            Some((t0, w0)) if t > t0 && t - t0 <= MAX_GAP => {
                let dt = t - t0;
                let k = dt / (TILT_RATE_FILTER + dt);
                for ((r, now), before) in self.world_tilt_rate.iter_mut().zip(tr.world_tilt).zip(w0)
                {
                    *r += k * ((now - before) / dt - *r);
                }
            }
            Some((t0, _)) if t == t0 => {}
            _ => self.world_tilt_rate = [0.0; 2],
        }
        self.world_tilt = Some((t, tr.world_tilt));
        pl.tilt_to_reference(sp, tr)
    }

    /// The translational estimate `d̂` (m/s², world frame); zero when not running.
    pub fn translation(&self) -> [f64; 3] {
        self.d_v
    }

    /// The tilt estimate `d̂` (θ̈, φ̈, rad/s²); zero when not running.
    pub fn tilt(&self) -> [f64; 2] {
        self.d_tilt
    }

    /// A reference with the compensation for the law at the state `s`:
    /// `−d̂` in θ̈, φ̈, and in r̈3 the thrust that holds `g − d̂_3` along the
    /// vertical at the current tilt (the law's altitude rows are linearized
    /// at the operating point's tilt; a vehicle the position loop tilts by δ
    /// needs `1/cos δ` of the thrust, PX4's thrust-vector projection).
    pub fn compensate(&self, law: &FeedbackLaw, s: &StateVector, mut r: Reference) -> Reference {
        let (theta, phi) = (law.op.x[1], law.op.x[2]);
        let (t0, f0, memo) = self.c_op_memo.get();
        let c_op = if (t0.to_bits(), f0.to_bits()) == (theta.to_bits(), phi.to_bits()) {
            memo
        } else {
            let c = theta.cos() * phi.cos();
            self.c_op_memo.set((theta, phi, c));
            c
        };
        let c = (s[1].cos() * s[2].cos()).max(0.5);
        let g = self.g;
        r.accel = [
            -self.d_tilt[0],
            -self.d_tilt[1],
            c_op * (g - self.d_v[2]) / c - g,
        ];
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_parameters_are_named() {
        for (p, name) in [
            (
                RejectionParams {
                    translation_bandwidth: 0.0,
                    ..Default::default()
                },
                "translation_bandwidth",
            ),
            (
                RejectionParams {
                    tilt_bandwidth: f64::NAN,
                    ..Default::default()
                },
                "tilt_bandwidth",
            ),
            (
                RejectionParams {
                    tilt_margin_kept: 1.5,
                    ..Default::default()
                },
                "tilt_margin_kept",
            ),
            (
                RejectionParams {
                    max_tilt: 0.7,
                    ..Default::default()
                },
                "max_tilt",
            ),
        ] {
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
        assert!(RejectionParams::default().validate().is_ok());
    }
}
