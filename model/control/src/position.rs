//! Position hold, go-to and landing: a cascaded loop on top of the attitude
//! law of Theorem 8 (beyond the thesis, which stops at attitude).
//!
//! The attitude law `δu = −K δX` (Theorem 8, (6.9)) is designed at an
//! operating point (Definition 9, (4.33)–(4.38)) on the linearization
//! (6.1)–(6.6); it holds `(θ_op, φ_op)` and the altitude. This module gives it
//! references instead, the way a flight controller cascades its loops
//! (PX4's multicopter position controller [PX4]: position error → velocity
//! setpoint (limited) → acceleration → thrust vector, with the vertical thrust
//! served before the horizontal and a margin kept for it, `MPC_THR_XY_MARG`):
//!
//! 1. the setpoint: the position held, or a minimum-jerk move to a goal
//!    [FH85] timed so that its peak speed and acceleration stay within
//!    [`PositionParams::max_speed`], `max_vertical_speed`, `max_acceleration`;
//! 2. horizontal, world frame: `v_sp = v_ref + sat(k_p (p_ref − p), v_max)`,
//!    `a = a_ref + k_v (v_sp − v)`, with `s² + k_v s + k_v k_p` having the
//!    [`PositionParams::poles`];
//! 3. the thrust vector: vertical `g + a_ref,3` first; the horizontal part
//!    gets what the thrust left within `[u_min, u_max]` allows
//!    ([`FeedbackLaw::thrust_headroom`]), at least the margin; its tilt is
//!    limited to [`PositionParams::max_tilt`];
//! 4. the tilt offsets: translation (3.27)–(3.29) linearized at the operating
//!    point, `δr̈_ψ = (T/m) J (δθ, δφ)` with `J = ∂(sθ cφ, −sφ)/∂(θ, φ)` in
//!    the yaw frame (ZYX Euler angles (2.7)–(2.10)); the world demand is
//!    rotated into the yaw frame by the current ψ, so the loop works for a
//!    vehicle that spins at ψ̇* (type II with drag, docs/physics.md): a tilt
//!    fixed in the world is, in the yaw frame, a tilt turning at −ψ̇, and its
//!    rate `(θ̇_ref, φ̇_ref)` is given with it, so that the attitude law does
//!    not fight the rotation (a spin axis fixed in space needs no torque).
//!
//! The attitude law is not designed again: the offsets are small (at most
//! `max_tilt`) and the linearization at the operating point holds there.
//! Altitude is the law's own altitude rows, fed the setpoint's `r3`, `ṙ3`.
//! Landing descends where the vehicle is at [`PositionParams::landing_speed`]
//! (the altitude reference of `scenario::landing_reference`) with x, y held;
//! on the ground the motors are at u_min, and a goal with z > 0 takes off.
//!
//! References:
//! - [PX4] PX4 Autopilot, `src/modules/mc_pos_control/PositionControl/PositionControl.cpp`
//!   (`_positionControl`, `_velocityControl`, `_accelerationControl`) and the
//!   parameter reference of `MPC_THR_XY_MARG`, `MPC_TILTMAX_AIR`, `MPC_XY_VEL_MAX`,
//!   docs.px4.io, v1.14.
//! - [FH85] T. Flash, N. Hogan, "The coordination of arm movements: an
//!   experimentally confirmed mathematical model," J. Neuroscience 5(7), 1985,
//!   pp. 1688–1703 (the minimum-jerk profile `10τ³ − 15τ⁴ + 6τ⁵`).

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use crate::feedback::{FeedbackLaw, Reference};
use multirotor_thesis::dynamics::{Dynamics, StateVector};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::gain::PolePair;

/// The position loop's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PositionParams {
    /// Closed-loop poles of each horizontal axis, `s² + k_v s + k_v k_p`.
    pub poles: PolePair,
    /// Largest tilt (rad) the loop asks for (PX4's `MPC_TILTMAX_AIR`).
    pub max_tilt: f64,
    /// Largest horizontal speed (m/s) of a move and of the position loop's velocity setpoint.
    pub max_speed: f64,
    /// Largest vertical speed (m/s) of a move.
    pub max_vertical_speed: f64,
    /// Largest horizontal acceleration (m/s²) of a move's profile.
    pub max_acceleration: f64,
    /// Largest vertical acceleration (m/s²) of a move's profile; a move is
    /// also kept within 40 % of the thrust the limits leave
    /// ([`PositionLoop::move_limits`]).
    pub max_vertical_acceleration: f64,
    /// Share of the thrust kept for horizontal control when the vertical is
    /// saturated (PX4's `MPC_THR_XY_MARG`), 0 ≤ margin < 1.
    pub thrust_xy_margin: f64,
    /// Farthest goal (m, horizontal, from where the vehicle is) accepted.
    pub max_goal_distance: f64,
    /// Highest goal altitude (m) accepted.
    pub max_altitude: f64,
    /// Descent speed of a landing (m/s), at most 0.5.
    pub landing_speed: f64,
}

impl Default for PositionParams {
    /// Poles −1.2, −0.6; tilt ≤ 0.15 rad; moves at ≤ 1 m/s horizontal,
    /// 0.5 m/s vertical, 1 m/s²; margin 0.3 (PX4's default); goals within
    /// 50 m and up to 100 m high; landing at 0.3 m/s.
    fn default() -> Self {
        PositionParams {
            poles: PolePair(-1.2, -0.6),
            max_tilt: 0.15,
            max_speed: 1.0,
            max_vertical_speed: 0.5,
            max_acceleration: 1.0,
            max_vertical_acceleration: 1.0,
            thrust_xy_margin: 0.3,
            max_goal_distance: 50.0,
            max_altitude: 100.0,
            landing_speed: 0.3,
        }
    }
}

impl PositionParams {
    /// Reject what the loop cannot use, naming the parameter.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.poles.validate("position_poles")?;
        let bad = |name: &str, reason: String| {
            Err(ModelError::InvalidParameter {
                name: name.into(),
                reason,
            })
        };
        if !(self.max_tilt.is_finite() && self.max_tilt > 0.0 && self.max_tilt < 1.0) {
            return bad(
                "max_tilt",
                format!("must be in (0, 1) rad, got {}", self.max_tilt),
            );
        }
        for (name, v) in [
            ("max_speed", self.max_speed),
            ("max_vertical_speed", self.max_vertical_speed),
            ("max_acceleration", self.max_acceleration),
            ("max_vertical_acceleration", self.max_vertical_acceleration),
            ("max_goal_distance", self.max_goal_distance),
            ("max_altitude", self.max_altitude),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be finite and positive, got {v}"));
            }
        }
        if !(self.thrust_xy_margin.is_finite() && (0.0..1.0).contains(&self.thrust_xy_margin)) {
            return bad(
                "thrust_xy_margin",
                format!("must be in [0, 1), got {}", self.thrust_xy_margin),
            );
        }
        if !(self.landing_speed.is_finite()
            && self.landing_speed > 0.0
            && self.landing_speed <= 0.5)
        {
            return bad(
                "landing_speed",
                format!(
                    "must be in (0, 0.5] m/s (touchdown at ≤ 0.5 m/s), got {}",
                    self.landing_speed
                ),
            );
        }
        Ok(())
    }

    /// `(k_p, k_v)` of the cascade: `k_v = −(p1 + p2)`, `k_p = p1 p2 / k_v`.
    pub fn gains(&self) -> (f64, f64) {
        let (kpv, kv) = self.poles.gains();
        (kpv / kv, kv)
    }
}

/// Where the position loop steers at one instant (world frame, e3 up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint {
    pub p: [f64; 3],
    pub v: [f64; 3],
    pub a: [f64; 3],
}

/// A minimum-jerk move from `from` to `to` that starts at `t0` [FH85],
/// from rest or, when a goal changes in flight, from the setpoint's
/// velocity `v0` and acceleration `a0` (the quintic with those boundary
/// values, ending at rest on `to`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    pub from: [f64; 3],
    pub to: [f64; 3],
    pub t0: f64,
    /// 0: hold `to`.
    pub duration: f64,
    /// Velocity (m/s) and acceleration (m/s²) at `t0`; zero from rest.
    pub v0: [f64; 3],
    pub a0: [f64; 3],
}

/// How near (m) a goal must be to the goal being flown to be the same goal.
pub const SAME_GOAL_DISTANCE: f64 = 1e-3;

/// Peak speed of `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` over a distance d in time T: 15/8 · d/T.
const MIN_JERK_PEAK_SPEED: f64 = 15.0 / 8.0;
/// Peak acceleration: 10/√3 · d/T².
const MIN_JERK_PEAK_ACCELERATION: f64 = 5.773_502_691_896_258;

impl Move {
    /// Hold `p` from `t`.
    pub fn hold(p: [f64; 3], t: f64) -> Self {
        Move {
            from: p,
            to: p,
            t0: t,
            duration: 0.0,
            v0: [0.0; 3],
            a0: [0.0; 3],
        }
    }

    /// A move from the setpoint `sp` (its position, velocity and
    /// acceleration: a goal changed in flight goes on without braking) to
    /// `to` at rest, the shortest whose speed and acceleration keep the
    /// limits (searched over the duration on a 5 % grid; the limits are
    /// checked on 200 samples; what the setpoint already has counts as within
    /// them). Carrying the acceleration too is tried first; where no
    /// duration allows it (the initial acceleration held longer overshoots),
    /// the move starts at the setpoint's position and velocity with zero
    /// acceleration, which a long enough move always allows. From rest it is
    /// [`Move::new`].
    pub fn from_setpoint(sp: &Setpoint, to: [f64; 3], t0: f64, params: &PositionParams) -> Self {
        let at_rest = sp.v.iter().chain(sp.a.iter()).all(|v| *v == 0.0);
        let rest = Move::new(sp.p, to, t0, params);
        if at_rest {
            return rest;
        }
        let hypot = |v: &[f64; 3]| v[0].hypot(v[1]);
        // a time scale even when the distance is 0 (stop where it is)
        let base = [
            rest.duration,
            2.0 * hypot(&sp.v) / params.max_acceleration,
            2.0 * sp.v[2].abs() / params.max_vertical_acceleration,
            1e-2,
        ]
        .into_iter()
        .fold(0.0f64, f64::max);
        let tol = 1.0 + 1e-6;
        let within = |m: &Move| {
            let (mut v, mut vz, mut a, mut az) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for k in 0..=200 {
                let s = m.at(m.t0 + m.duration * f64::from(k) / 200.0);
                v = v.max(hypot(&s.v));
                vz = vz.max(s.v[2].abs());
                a = a.max(hypot(&s.a));
                az = az.max(s.a[2].abs());
            }
            v <= params.max_speed.max(hypot(&sp.v)) * tol
                && vz <= params.max_vertical_speed.max(sp.v[2].abs()) * tol
                && a <= params.max_acceleration.max(hypot(&m.a0)) * tol
                && az <= params.max_vertical_acceleration.max(m.a0[2].abs()) * tol
        };
        for a0 in [sp.a, [0.0; 3]] {
            let mut duration = 0.5 * base;
            for _ in 0..160 {
                let m = Move {
                    from: sp.p,
                    to,
                    t0,
                    duration,
                    v0: sp.v,
                    a0,
                };
                if within(&m) {
                    return m;
                }
                duration *= 1.05;
            }
        }
        // not reached with finite limits; the old way: from the setpoint at rest
        rest
    }

    /// A move timed so that neither speed nor acceleration exceeds the limits.
    pub fn new(from: [f64; 3], to: [f64; 3], t0: f64, params: &PositionParams) -> Self {
        let dxy = (to[0] - from[0]).hypot(to[1] - from[1]);
        let dz = (to[2] - from[2]).abs();
        let duration = [
            MIN_JERK_PEAK_SPEED * dxy / params.max_speed,
            MIN_JERK_PEAK_SPEED * dz / params.max_vertical_speed,
            (MIN_JERK_PEAK_ACCELERATION * dxy / params.max_acceleration).sqrt(),
            (MIN_JERK_PEAK_ACCELERATION * dz / params.max_vertical_acceleration).sqrt(),
        ]
        .into_iter()
        .fold(0.0f64, f64::max);
        Move {
            from,
            to,
            t0,
            duration,
            v0: [0.0; 3],
            a0: [0.0; 3],
        }
    }

    /// The setpoint at `t`.
    pub fn at(&self, t: f64) -> Setpoint {
        let tau = if self.duration > 0.0 {
            ((t - self.t0) / self.duration).clamp(0.0, 1.0)
        } else {
            1.0
        };
        if tau >= 1.0 {
            return Setpoint {
                p: self.to,
                ..Default::default()
            };
        }
        let tt = self.duration;
        let (t2, t3) = (tau * tau, tau * tau * tau);
        if self.v0.iter().chain(self.a0.iter()).any(|v| *v != 0.0) {
            return self.quintic_at(tau);
        }
        let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
        let sd = 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / tt;
        let sdd = (60.0 * tau - 180.0 * t2 + 120.0 * t3) / (tt * tt);
        let mut sp = Setpoint::default();
        for i in 0..3 {
            let d = self.to[i] - self.from[i];
            sp.p[i] = self.from[i] + s * d;
            sp.v[i] = sd * d;
            sp.a[i] = sdd * d;
        }
        sp
    }

    /// The quintic in `τ ∈ [0, 1)` with `x(0) = from`, `ẋ(0) = v0`,
    /// `ẍ(0) = a0` and `x(1) = to`, `ẋ(1) = ẍ(1) = 0`: with `V = v0 T`,
    /// `A = a0 T²` and `e0 = d − V − A/2`, `e1 = −V − A`, `e2 = −A`, the
    /// coefficients of τ³, τ⁴, τ⁵ are `10e0 − 4e1 + e2/2`,
    /// `−15e0 + 7e1 − e2`, `6e0 − 3e1 + e2/2` (from rest: `10d, −15d, 6d`).
    fn quintic_at(&self, tau: f64) -> Setpoint {
        let tt = self.duration;
        let (t2, t3, t4) = (tau * tau, tau * tau * tau, tau * tau * tau * tau);
        let mut sp = Setpoint::default();
        for i in 0..3 {
            let d = self.to[i] - self.from[i];
            let (v, a) = (self.v0[i] * tt, self.a0[i] * tt * tt);
            let (e0, e1, e2) = (d - v - 0.5 * a, -v - a, -a);
            let c3 = 10.0 * e0 - 4.0 * e1 + 0.5 * e2;
            let c4 = -15.0 * e0 + 7.0 * e1 - e2;
            let c5 = 6.0 * e0 - 3.0 * e1 + 0.5 * e2;
            sp.p[i] = self.from[i] + v * tau + 0.5 * a * t2 + c3 * t3 + c4 * t4 + c5 * t4 * tau;
            sp.v[i] = (v + a * tau + 3.0 * c3 * t2 + 4.0 * c4 * t3 + 5.0 * c5 * t4) / tt;
            sp.a[i] = (a + 6.0 * c3 * tau + 12.0 * c4 * t2 + 20.0 * c5 * t3) / (tt * tt);
        }
        sp
    }
}

/// The tilt references one state asks for, and whether a limit shaped them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TiltReference {
    /// `(δθ_ref, δφ_ref)` (rad), yaw frame.
    pub tilt: [f64; 2],
    /// `(θ̇_ref, φ̇_ref)` (rad/s): the rotation of the world demand in the yaw frame.
    pub tilt_rate: [f64; 2],
    /// The tilt or thrust limit cut the horizontal acceleration asked for.
    pub limited: bool,
    /// The thrust vector's horizontal over vertical part (world frame, after
    /// the limits): what [`crate::rejection::DisturbanceObserver`] differentiates.
    pub world_tilt: [f64; 2],
}

/// Share of the thrust headroom a move's vertical acceleration may use: the
/// rest is left to the altitude feedback (a spinning octo with two motors
/// that can move has only 0.42 m/s² of it, and a climb at 1 m/s² saturates
/// them, changes the spin and loses the attitude).
const MOVE_HEADROOM_SHARE: f64 = 0.4;

/// The horizontal loop at one operating point.
#[derive(Debug, Clone)]
pub struct PositionLoop {
    params: PositionParams,
    /// The vertical acceleration left within the limits (m/s²), [`FeedbackLaw::thrust_headroom`].
    headroom: f64,
    /// Total thrust acceleration available (m/s²) within the limits.
    a_max: f64,
    g: f64,
    /// `J⁻¹`, `J = ∂(sθ cφ, −sφ)/∂(θ, φ)` at the operating point.
    j_inv: Matrix2<f64>,
    /// `tan(params.max_tilt)`, the limit on the thrust vector's tilt (once, not every step).
    tan_max_tilt: f64,
}

impl PositionLoop {
    /// The loop for a law; an error if the operating point is no hover
    /// (its thrust has a horizontal part: no position can be held) or leaves
    /// no thrust to tilt with.
    pub fn new(
        dynamics: &Dynamics,
        law: &FeedbackLaw,
        params: PositionParams,
    ) -> Result<Self, ModelError> {
        params.validate()?;
        let fp = dynamics.frame().params();
        let [_, theta, phi] = law.op.x;
        let thrust_acc = dynamics.thrust_row().dot(&law.op.u) / fp.mass;
        let vertical = thrust_acc * theta.cos() * phi.cos();
        let horizontal = thrust_acc * (theta.sin() * phi.cos()).hypot(phi.sin());
        if !(horizontal <= 1e-6 * fp.g && (vertical - fp.g).abs() <= 1e-3 * fp.g) {
            return Err(ModelError::Infeasible(format!(
                "position hold needs a hover operating point (thrust g up, none sideways); \
                 this one accelerates {horizontal:.3} m/s² sideways and {:.3} m/s² up",
                vertical - fp.g
            )));
        }
        let headroom = law.thrust_headroom().unwrap_or(0.0);
        let a_max = thrust_acc + headroom / (theta.cos() * phi.cos());
        if a_max.is_nan() || a_max <= fp.g * 1.0001 {
            return Err(ModelError::Infeasible(
                "position hold: no thrust left within [u_min, u_max] to tilt with".into(),
            ));
        }
        let j = Matrix2::new(
            theta.cos() * phi.cos(),
            -theta.sin() * phi.sin(),
            0.0,
            -phi.cos(),
        );
        let j_inv = j
            .try_inverse()
            .ok_or(ModelError::SingularAttitude { theta })?;
        Ok(PositionLoop {
            tan_max_tilt: params.max_tilt.tan(),
            params,
            headroom,
            a_max,
            g: fp.g,
            j_inv,
        })
    }

    pub fn params(&self) -> &PositionParams {
        &self.params
    }

    /// The limits a move flown by this loop keeps: the parameters, with the
    /// vertical acceleration within 40 % of the thrust headroom and the
    /// horizontal within 40 % of [`PositionLoop::max_horizontal_acceleration`].
    pub fn move_limits(&self) -> PositionParams {
        let mut p = self.params;
        p.max_vertical_acceleration = p
            .max_vertical_acceleration
            .min(MOVE_HEADROOM_SHARE * self.headroom);
        p.max_acceleration = p
            .max_acceleration
            .min(MOVE_HEADROOM_SHARE * self.max_horizontal_acceleration());
        p
    }

    /// Largest horizontal acceleration (m/s²) the thrust allows with the
    /// vertical served first (hover).
    pub fn max_horizontal_acceleration(&self) -> f64 {
        (self.a_max * self.a_max - self.g * self.g).max(0.0).sqrt()
    }

    /// The tilt references for a plant state and a setpoint (none on the
    /// ground: the legs and the friction hold it there).
    pub fn tilt_reference(&self, s: &StateVector, sp: &Setpoint, on_ground: bool) -> TiltReference {
        self.tilt_reference_rejecting(s, sp, on_ground, [0.0; 3], [0.0; 2])
    }

    /// [`PositionLoop::tilt_reference`] with a disturbance acceleration
    /// `d` (m/s², world frame: what acts on the vehicle beyond the model,
    /// [`crate::rejection::DisturbanceObserver`]) taken off the thrust vector:
    /// `a = a_ref + k_v (v_sp − v) − d`, vertical `g + a_ref,3 − d_3`, then
    /// the same limits. `world_tilt_rate` is the rate of change of the
    /// world-frame thrust tilt ([`TiltReference::world_tilt`]), given to the
    /// attitude law as a rate reference with the rotation into the yaw frame,
    /// so that the tilt follows without the lag `K_d/K_p` of the attitude law.
    pub fn tilt_reference_rejecting(
        &self,
        s: &StateVector,
        sp: &Setpoint,
        on_ground: bool,
        d: [f64; 3],
        world_tilt_rate: [f64; 2],
    ) -> TiltReference {
        if on_ground {
            return TiltReference::default();
        }
        let (kp, kv) = self.params.gains();
        let e = Vector2::new(sp.p[0] - s[6], sp.p[1] - s[7]);
        let v = Vector2::new(s[9], s[10]);
        // PX4's cascade: a velocity setpoint from the position error, limited
        let mut v_corr = kp * e;
        let n = v_corr.norm();
        if n > self.params.max_speed {
            v_corr *= self.params.max_speed / n;
        }
        let v_sp = Vector2::new(sp.v[0], sp.v[1]) + v_corr;
        let mut a_xy = Vector2::new(sp.a[0], sp.a[1]) + kv * (v_sp - v) - Vector2::new(d[0], d[1]);
        // vertical before horizontal, keeping a margin for it (MPC_THR_XY_MARG)
        let a_z = (self.g + sp.a[2] - d[2]).max(0.1 * self.g);
        let n = a_xy.norm();
        let kept = n.min(self.params.thrust_xy_margin * self.a_max);
        let a_z_lim = a_z.min((self.a_max * self.a_max - kept * kept).max(0.0).sqrt());
        let a_xy_max = (self.a_max * self.a_max - a_z_lim * a_z_lim)
            .max(0.0)
            .sqrt();
        let mut limited = false;
        if n > a_xy_max {
            a_xy *= a_xy_max / n;
            limited = true;
        }
        // the tilt of the thrust vector, limited
        let mut t = a_xy / a_z_lim;
        let tan_max = self.tan_max_tilt;
        let tn = t.norm();
        if tn > tan_max {
            t *= tan_max / tn;
            limited = true;
        }
        let tn = t.norm();
        let scale = if tn > 1e-12 { tn.atan() / tn } else { 1.0 };
        // world → yaw frame by the current ψ, and the rotation's rate
        let (sn, cs) = s[0].sin_cos();
        let t_psi = Vector2::new(cs * t[0] + sn * t[1], -sn * t[0] + cs * t[1]);
        let w = Vector2::new(world_tilt_rate[0], world_tilt_rate[1]);
        let t_psi_dot = s[3] * Vector2::new(t_psi[1], -t_psi[0])
            + Vector2::new(cs * w[0] + sn * w[1], -sn * w[0] + cs * w[1]);
        let tilt = self.j_inv * t_psi * scale;
        let rate = self.j_inv * t_psi_dot * scale;
        TiltReference {
            tilt: [tilt[0], tilt[1]],
            tilt_rate: [rate[0], rate[1]],
            limited,
            world_tilt: [t[0], t[1]],
        }
    }

    /// The law's full reference: tilt offsets and the setpoint's altitude.
    pub fn reference(&self, s: &StateVector, sp: &Setpoint, on_ground: bool) -> Reference {
        self.tilt_to_reference(sp, self.tilt_reference(s, sp, on_ground))
    }

    /// The law's reference for tilt references and a setpoint.
    pub fn tilt_to_reference(&self, sp: &Setpoint, t: TiltReference) -> Reference {
        Reference {
            r3: sp.p[2],
            r3_dot: sp.v[2],
            tilt: t.tilt,
            tilt_rate: t.tilt_rate,
            ..Default::default()
        }
    }

    /// The same loop with another tilt limit (rad, in (0, 1)), e.g.
    /// [`tilt_limit_from_margin`]'s.
    pub fn with_max_tilt(mut self, max_tilt: f64) -> Result<Self, ModelError> {
        self.params.max_tilt = max_tilt;
        self.params.validate()?;
        self.tan_max_tilt = max_tilt.tan();
        Ok(self)
    }
}

/// The tilt limit that follows the operating point's margin (beyond the
/// thesis; docs/disturbance.md): the largest tilt δ ≤ `cap` at which the
/// point still keeps `kept` (0 < kept ≤ 1) of its tilt margin
/// ([`multirotor_thesis::tilt_margin`]).
///
/// Held tilted by δ at its altitude, a hovering vehicle needs `1/cos δ`
/// times the thrust: its inputs are `u_op / cos δ` (the torque rows are
/// linear in u, so they stay balanced), closer to `u_max` and farther from
/// `u_min`, and the tilt accelerations the limits still leave
/// ([`FeedbackLaw::tilt_reach_scaled`]) change with them. The margin is
/// concave along that ray, so the tilt is found by bisection on `1/cos δ`
/// (24 halvings, four small LPs each). A point without margin gets `fallback`.
pub fn tilt_limit_from_margin(law: &FeedbackLaw, kept: f64, cap: f64, fallback: f64) -> f64 {
    let margin = |scale: f64| {
        law.tilt_reach_scaled(scale)
            .into_iter()
            .fold(f64::INFINITY, f64::min)
    };
    let m0 = margin(1.0);
    if !(m0.is_finite() && m0 > 0.0 && kept > 0.0 && cap > 0.0) {
        return fallback;
    }
    let need = kept.min(1.0) * m0;
    let s_cap = 1.0 / cap.cos();
    if margin(s_cap) >= need {
        return cap;
    }
    let (mut lo, mut hi) = (1.0, s_cap);
    for _ in 0..24 {
        let mid = 0.5 * (lo + hi);
        if margin(mid) >= need {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (1.0 / lo).acos().max(fallback.min(cap))
}

/// Largest yaw rate (rad/s) of a yaw move (PX4's `MPC_YAWRAUTO_MAX` is 45°/s).
pub const MAX_YAW_RATE: f64 = 0.5;

/// A minimum-jerk yaw move [FH85] from `from` by `delta` (the shorter way
/// round, |delta| ≤ π) that starts at `t0`, its peak rate [`MAX_YAW_RATE`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawMove {
    pub from: f64,
    pub delta: f64,
    pub t0: f64,
    pub duration: f64,
}

impl YawMove {
    /// From `from` to `to` (rad), the shorter way round.
    pub fn new(from: f64, to: f64, t0: f64) -> Self {
        let delta = multirotor_thesis::linearize::wrap_angle(to - from);
        YawMove {
            from,
            delta,
            t0,
            duration: MIN_JERK_PEAK_SPEED * delta.abs() / MAX_YAW_RATE,
        }
    }

    /// Where the move ends, in (−π, π].
    pub fn to(&self) -> f64 {
        multirotor_thesis::linearize::wrap_angle(self.from + self.delta)
    }

    /// `(ψ, ψ̇)` at `t`.
    pub fn at(&self, t: f64) -> (f64, f64) {
        if self.duration <= 0.0 || t >= self.t0 + self.duration {
            return (self.to(), 0.0);
        }
        let tau = ((t - self.t0) / self.duration).max(0.0);
        let t2 = tau * tau;
        let s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2);
        let sd = 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / self.duration;
        (
            multirotor_thesis::linearize::wrap_angle(self.from + s * self.delta),
            sd * self.delta,
        )
    }
}

/// The yaw (rad) of an orientation quaternion (ZYX Euler angles (2.7)–(2.10)),
/// None for one that is not a rotation (zero or not finite: no yaw given).
pub fn yaw_of_quaternion(x: f64, y: f64, z: f64, w: f64) -> Option<f64> {
    let n = (x * x + y * y + z * z + w * w).sqrt();
    if !(n.is_finite() && n > 1e-6) {
        return None;
    }
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    Some((2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)))
}

/// What the vehicle is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Holding a position or moving to a goal.
    Flying,
    /// Descending where it is: since `t0` from `z0`.
    Landing { t0: f64, z0: f64 },
    /// On the ground with the motors at u_min.
    Landed,
}

/// Goals, landing and take-off: the setpoint over time.
#[derive(Debug, Clone)]
pub struct Mission {
    params: PositionParams,
    target: Move,
    phase: Phase,
    /// A goal's yaw, where the law feeds yaw back; None holds the operating point's.
    yaw: Option<YawMove>,
}

impl Mission {
    /// Hold `p` from `t`.
    pub fn new(params: PositionParams, p: [f64; 3], t: f64) -> Self {
        Mission {
            params,
            target: Move::hold(p, t),
            phase: Phase::Flying,
            yaw: None,
        }
    }

    /// Turn to `yaw` (rad) from `psi` (the yaw now, or the yaw setpoint's)
    /// at `t`; false when that yaw is already the goal's (within 1 mrad).
    pub fn set_yaw(&mut self, t: f64, psi: f64, yaw: f64) -> bool {
        let from = self.yaw_setpoint(t).map_or(psi, |(p, _)| p);
        if let Some(m) = &self.yaw {
            if multirotor_thesis::linearize::wrap_angle(m.to() - yaw).abs() <= 1e-3 {
                return false;
            }
        }
        self.yaw = Some(YawMove::new(from, yaw, t));
        true
    }

    /// The yaw setpoint `(ψ, ψ̇)` at `t`, if a goal gave one.
    pub fn yaw_setpoint(&self, t: f64) -> Option<(f64, f64)> {
        self.yaw.map(|m| m.at(t))
    }

    /// The goal's yaw (rad), if one was given.
    pub fn yaw_goal(&self) -> Option<f64> {
        self.yaw.map(|m| m.to())
    }

    /// The goal being flown (m): where a move ends.
    pub fn goal_position(&self) -> [f64; 3] {
        self.target.to
    }

    pub fn params(&self) -> &PositionParams {
        &self.params
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Descending to land.
    pub fn landing(&self) -> bool {
        matches!(self.phase, Phase::Landing { .. })
    }

    /// On the ground, motors at u_min.
    pub fn landed(&self) -> bool {
        self.phase == Phase::Landed
    }

    /// Where it holds (the goal of a move; on the ground below a landing).
    pub fn hold_position(&self) -> [f64; 3] {
        let mut p = self.target.to;
        if self.phase != Phase::Flying {
            p[2] = 0.0;
        }
        p
    }

    /// Distance (m) from `p` to [`Mission::hold_position`].
    pub fn distance_to_go(&self, p: [f64; 3]) -> f64 {
        let h = self.hold_position();
        ((h[0] - p[0]).powi(2) + (h[1] - p[1]).powi(2) + (h[2] - p[2]).powi(2)).sqrt()
    }

    /// Go to `goal` (world, m) from `p` (where the vehicle is) at `t`:
    /// `goal[2] > 0` is the altitude, `goal[2] = 0` keeps the altitude held.
    /// Landed, a goal with z > 0 takes off. Refused (the reason, nothing
    /// changed): not finite, below the ground, higher than `max_altitude`,
    /// farther than `max_goal_distance`, or z = 0 on the ground.
    /// The move keeps `limits` (the loop's [`PositionLoop::move_limits`]).
    ///
    /// Flying, a goal within [`SAME_GOAL_DISTANCE`] of the goal being flown
    /// changes nothing (`Ok(false)`: a publisher that repeats its goal does
    /// not restart the move); a different one starts from the current
    /// setpoint's position, velocity and acceleration
    /// ([`Move::from_setpoint`]), so it never brakes first. `Ok(true)`: a new move.
    pub fn goal(
        &mut self,
        t: f64,
        p: [f64; 3],
        goal: [f64; 3],
        limits: &PositionParams,
    ) -> Result<bool, String> {
        if goal.iter().chain(p.iter()).any(|v| !v.is_finite()) {
            return Err(format!("goal {goal:?} is not finite"));
        }
        if goal[2] < 0.0 {
            return Err(format!("goal altitude {} m is below the ground", goal[2]));
        }
        if goal[2] > self.params.max_altitude {
            return Err(format!(
                "goal altitude {} m is above max_altitude {} m",
                goal[2], self.params.max_altitude
            ));
        }
        let d = (goal[0] - p[0]).hypot(goal[1] - p[1]);
        if d > self.params.max_goal_distance {
            return Err(format!(
                "goal is {d:.1} m away, farther than max_goal_distance {} m",
                self.params.max_goal_distance
            ));
        }
        let (from, z) = match self.phase {
            Phase::Flying => {
                let sp = self.target.at(t);
                let z = if goal[2] > 0.0 {
                    goal[2]
                } else {
                    self.target.to[2]
                };
                let to = self.target.to;
                let same =
                    ((goal[0] - to[0]).powi(2) + (goal[1] - to[1]).powi(2) + (z - to[2]).powi(2))
                        .sqrt()
                        <= SAME_GOAL_DISTANCE;
                if same {
                    return Ok(false);
                }
                (sp, z)
            }
            Phase::Landing { .. } if goal[2] == 0.0 => {
                return Err("landing: give z > 0 to climb again".into());
            }
            Phase::Landed if goal[2] == 0.0 => {
                return Err("landed: give z > 0 to take off".into());
            }
            Phase::Landing { .. } | Phase::Landed => (
                Setpoint {
                    p,
                    ..Default::default()
                },
                goal[2],
            ),
        };
        self.target = Move::from_setpoint(&from, [goal[0], goal[1], z], t, limits);
        self.phase = Phase::Flying;
        Ok(true)
    }

    /// Land where the vehicle is (`p` at `t`); already landing or landed: nothing changes.
    pub fn land(&mut self, t: f64, p: [f64; 3]) {
        if self.phase != Phase::Flying {
            return;
        }
        self.target = Move::hold(p, t);
        self.phase = Phase::Landing { t0: t, z0: p[2] };
    }

    /// Advance the phase: a landing that reached the ground is landed.
    pub fn update(&mut self, on_ground: bool) {
        if on_ground && self.landing() {
            self.phase = Phase::Landed;
        }
    }

    /// The setpoint at `t`: the move, or during a landing x, y held and the
    /// altitude descending at `landing_speed` to 0.2 m below the ground (so
    /// that it touches down).
    pub fn setpoint(&self, t: f64) -> Setpoint {
        let mut sp = self.target.at(t);
        match self.phase {
            Phase::Flying => {}
            Phase::Landing { t0, z0 } => {
                let r3 = (z0 - self.params.landing_speed * (t - t0)).max(-0.2);
                sp.p[2] = r3;
                sp.v[2] = if r3 > -0.2 {
                    -self.params.landing_speed
                } else {
                    0.0
                };
                sp.a[2] = 0.0;
            }
            Phase::Landed => {
                sp.p[2] = 0.0;
                sp.v[2] = 0.0;
            }
        }
        sp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_keeps_its_limits_and_ends_at_rest_on_the_goal() {
        let p = PositionParams::default();
        let m = Move::new([0.0, 0.0, 3.0], [2.0, -1.0, 4.0], 1.0, &p);
        let (mut vmax, mut vzmax, mut amax) = (0.0f64, 0.0f64, 0.0f64);
        let mut t = 1.0;
        while t < 1.0 + m.duration {
            let s = m.at(t);
            vmax = vmax.max(s.v[0].hypot(s.v[1]));
            vzmax = vzmax.max(s.v[2].abs());
            amax = amax.max(s.a[0].hypot(s.a[1])).max(s.a[2].abs());
            t += 1e-3;
        }
        assert!(vmax <= p.max_speed * (1.0 + 1e-6), "{vmax}");
        assert!(vzmax <= p.max_vertical_speed * (1.0 + 1e-6), "{vzmax}");
        assert!(
            amax <= p.max_acceleration.max(p.max_vertical_acceleration) * (1.0 + 1e-6),
            "{amax}"
        );
        // the speed limit binds for 2.24 m: 15/8 · 2.236 / 1 m/s
        assert!(
            (m.duration - 1.875 * 5f64.sqrt()).abs() < 1e-9,
            "{}",
            m.duration
        );
        let end = m.at(1.0 + m.duration + 0.1);
        assert_eq!(end.p, [2.0, -1.0, 4.0]);
        assert_eq!(end.v, [0.0; 3]);
        let start = m.at(1.0);
        assert_eq!(start.p, [0.0, 0.0, 3.0]);
        assert!(start
            .v
            .iter()
            .chain(start.a.iter())
            .all(|v| v.abs() < 1e-12));
    }

    #[test]
    fn a_move_from_a_moving_setpoint_keeps_its_velocity_and_ends_at_rest() {
        let p = PositionParams::default();
        let first = Move::new([0.0, 0.0, 3.0], [2.0, -1.0, 4.0], 0.0, &p);
        let t_switch = 0.4 * first.duration;
        let sp = first.at(t_switch);
        assert!(sp.v[0].hypot(sp.v[1]) > 0.3, "{sp:?}");
        let second = Move::from_setpoint(&sp, [-1.0, 2.0, 3.0], t_switch, &p);
        // continuous in position and velocity at the switch (and in
        // acceleration where the move could carry it)
        let at = second.at(t_switch);
        for i in 0..3 {
            assert!((at.p[i] - sp.p[i]).abs() < 1e-12, "{at:?} {sp:?}");
            assert!((at.v[i] - sp.v[i]).abs() < 1e-12, "{at:?} {sp:?}");
            assert!((at.a[i] - second.a0[i]).abs() < 1e-9, "{at:?} {second:?}");
        }
        assert!(second.duration < 20.0, "{second:?}");
        // within the limits (what the setpoint had counts), at rest on the goal at the end
        let (mut vmax, mut amax) = (0.0f64, 0.0f64);
        let mut t = t_switch;
        while t < t_switch + second.duration {
            let s = second.at(t);
            vmax = vmax.max(s.v[0].hypot(s.v[1]));
            amax = amax.max(s.a[0].hypot(s.a[1]));
            t += 1e-3;
        }
        assert!(vmax <= p.max_speed * (1.0 + 1e-3), "{vmax}");
        assert!(amax <= p.max_acceleration * (1.0 + 1e-2), "{amax}");
        let end = second.at(t_switch + second.duration);
        assert_eq!(end.p, [-1.0, 2.0, 3.0]);
        let near = second.at(t_switch + second.duration * (1.0 - 1e-6));
        assert!(near.v.iter().all(|v| v.abs() < 1e-6), "{near:?}");
        // from rest it is the plain move
        let rest = Setpoint {
            p: [0.0, 0.0, 3.0],
            ..Default::default()
        };
        assert_eq!(Move::from_setpoint(&rest, [2.0, -1.0, 4.0], 0.0, &p), first);
    }

    #[test]
    fn the_goal_being_flown_again_changes_nothing_and_a_new_one_does_not_brake() {
        let p = PositionParams::default();
        let mut m = Mission::new(p, [0.0, 0.0, 3.0], 0.0);
        assert_eq!(m.goal(1.0, [0.0, 0.0, 3.0], [2.0, -1.0, 4.0], &p), Ok(true));
        let before = m.target;
        // repeated at 2 Hz during the move: the same move
        for k in 1..8 {
            let t = 1.0 + 0.5 * f64::from(k);
            let same = [2.0 + 4e-4, -1.0, 4.0 - 4e-4];
            assert_eq!(m.goal(t, [0.0, 0.0, 3.0], same, &p), Ok(false));
            assert_eq!(m.target, before);
        }
        // z = 0 keeps the altitude: the same goal as (2, -1, 4)
        assert_eq!(
            m.goal(3.0, [0.0, 0.0, 3.0], [2.0, -1.0, 0.0], &p),
            Ok(false)
        );
        // 2 mm away is another goal; it starts at the setpoint's velocity
        let v = m.setpoint(3.0).v;
        assert_eq!(
            m.goal(3.0, [0.0, 0.0, 3.0], [2.002, -1.0, 4.0], &p),
            Ok(true)
        );
        let after = m.setpoint(3.0).v;
        for i in 0..3 {
            assert!((after[i] - v[i]).abs() < 1e-12, "{v:?} -> {after:?}");
        }
        assert!(v[0].hypot(v[1]) > 0.1, "{v:?}");
    }

    #[test]
    fn yaw_moves_the_short_way_within_the_rate_and_quaternions_give_yaw() {
        let m = YawMove::new(3.0, -3.0, 0.0);
        // the short way: +0.283 rad through π
        assert!(
            (m.delta - (std::f64::consts::TAU - 6.0)).abs() < 1e-12,
            "{m:?}"
        );
        let mut peak = 0.0f64;
        let mut t = 0.0;
        while t < m.duration {
            peak = peak.max(m.at(t).1.abs());
            t += 1e-3;
        }
        assert!(peak <= MAX_YAW_RATE * (1.0 + 1e-6), "{peak}");
        assert!((m.at(m.duration + 1.0).0 + 3.0).abs() < 1e-12);
        let half = 0.7f64 / 2.0;
        let y = yaw_of_quaternion(0.0, 0.0, half.sin(), half.cos()).unwrap();
        assert!((y - 0.7).abs() < 1e-12, "{y}");
        assert_eq!(yaw_of_quaternion(0.0, 0.0, 0.0, 0.0), None);
        let mut mission = Mission::new(PositionParams::default(), [0.0, 0.0, 3.0], 0.0);
        assert!(mission.set_yaw(1.0, 0.0, 0.7));
        assert!(!mission.set_yaw(2.0, 0.1, 0.7 + 1e-4));
        assert_eq!(mission.yaw_goal(), Some(0.7));
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut p = PositionParams {
            poles: PolePair(0.5, -1.0),
            ..Default::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("position_poles"), "{e}");
        p.poles = PolePair(-1.0, -0.5);
        p.max_tilt = f64::NAN;
        assert!(p.validate().unwrap_err().to_string().contains("max_tilt"));
        p.max_tilt = 0.15;
        p.landing_speed = 0.8;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("landing_speed"));
        p.landing_speed = 0.3;
        p.thrust_xy_margin = 1.0;
        assert!(p.validate().is_err());
        p.thrust_xy_margin = 0.3;
        assert!(p.validate().is_ok());
    }

    #[test]
    fn goals_are_refused_with_the_reason_and_change_nothing() {
        let p = PositionParams::default();
        let mut m = Mission::new(p, [0.0, 0.0, 3.0], 0.0);
        for (goal, why) in [
            ([f64::NAN, 0.0, 3.0], "finite"),
            ([0.0, 0.0, -1.0], "below the ground"),
            ([0.0, 0.0, 1e3], "max_altitude"),
            ([100.0, 0.0, 3.0], "max_goal_distance"),
        ] {
            let e = m.goal(1.0, [0.0, 0.0, 3.0], goal, &p).unwrap_err();
            assert!(e.contains(why), "{e}");
            assert_eq!(m.hold_position(), [0.0, 0.0, 3.0]);
        }
        // z = 0 keeps the altitude held
        m.goal(1.0, [0.0, 0.0, 3.0], [1.0, 1.0, 0.0], &p).unwrap();
        assert_eq!(m.hold_position(), [1.0, 1.0, 3.0]);
        m.land(20.0, [1.0, 1.0, 3.0]);
        assert!(m.landing());
        let sp = m.setpoint(21.0);
        assert!((sp.p[2] - 2.7).abs() < 1e-12 && sp.v[2] == -0.3, "{sp:?}");
        assert_eq!(m.distance_to_go([1.0, 1.0, 3.0]), 3.0);
        m.update(true);
        assert!(m.landed());
        assert!(m.goal(40.0, [1.0, 1.0, 0.0], [1.0, 1.0, 0.0], &p).is_err());
        m.goal(40.0, [1.0, 1.0, 0.0], [1.0, 1.0, 2.0], &p).unwrap();
        assert!(!m.landed() && !m.landing());
        assert!(m.setpoint(41.0).v[2] > 0.0, "takes off");
    }
}
