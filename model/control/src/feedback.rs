//! Theorem 8 applied to the nonlinear plant: `u = u_op + δu`, `δu = −K δX`,
//! and the version that respects `[u_min, u_max]`.
//!
//! The thesis's chapter 6 loop asks for inputs far below zero. Within the
//! limits, when `u_op − K δX` leaves them, the command is redistributed: the
//! thrust, pitch and roll accelerations that `δu` asked for are kept exactly
//! when they can be, yaw given up first; when they cannot, a small LP over the
//! remaining motors keeps pitch and roll before thrust before yaw (the order of
//! PX4's desaturation); the result says it saturated.

use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

use multirotor_thesis::dynamics::StateVector;
use multirotor_thesis::frame::{MotorVector, MAX_MOTORS};
use multirotor_thesis::gain::Gain;
use multirotor_thesis::linearize::{Linearization, OperatingPoint, NX};

/// The tilt directions live with the tilt margin (the allocation's operating
/// points); the law names them too.
pub use multirotor_thesis::tilt_margin::TiltDirection;

/// What to do when `u_op − K δX` leaves `[u_min, u_max]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Saturation {
    /// Keep thrust, pitch and roll before yaw within the limits (default).
    #[default]
    Prioritized,
    /// Clamp each motor to its limits independently.
    Clamp,
}

/// A motor command and whether the limits shaped it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub u: MotorVector,
    /// A motor limit shaped the command (`u_op − K δX` left `[u_min, u_max]`).
    pub saturated: bool,
    /// Even so, the thrust, pitch and roll accelerations asked for were not all
    /// delivered (yaw alone may be given up without this).
    pub degraded: bool,
}

/// What the law steers to: the altitude reference and offsets of θ, φ (and
/// their rates) from the operating point's attitude. Zero offsets are the
/// thesis's loop, which holds the operating point itself.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// `r3_ref` (m) and `ṙ3_ref` (m/s).
    pub r3: f64,
    pub r3_dot: f64,
    /// `(δθ_ref, δφ_ref)` (rad) added to `(θ_op, φ_op)`.
    pub tilt: [f64; 2],
    /// `(θ̇_ref, φ̇_ref)` (rad/s).
    pub tilt_rate: [f64; 2],
    /// `δψ_ref` (rad) added to `ψ_op` and `ψ̇_ref` (rad/s): a yaw setpoint
    /// (a goal's orientation, [`crate::position::YawMove`]); 0 holds the
    /// operating point's yaw. Used only where the law feeds yaw back.
    pub psi: f64,
    pub psi_dot: f64,
    /// Extra accelerations `(θ̈, φ̈, r̈3)` (rad/s², m/s²) the law adds to its
    /// `δu` (a disturbance observer's compensation, [`crate::rejection`]):
    /// the least-norm `δu` over the remaining motors that gives them with ψ̈
    /// unchanged where the law designs yaw. Zero: the thesis's law.
    pub accel: [f64; 3],
}

impl Reference {
    /// The operating point's attitude at the altitude `r3`, `ṙ3`.
    pub fn altitude(r3: f64, r3_dot: f64) -> Self {
        Reference {
            r3,
            r3_dot,
            ..Default::default()
        }
    }
}

/// The feedback law around one operating point.
#[derive(Debug, Clone)]
pub struct FeedbackLaw {
    pub gain: Gain,
    pub op: OperatingPoint,
    /// Rows of G for ψ̈, θ̈, φ̈, r̈3 (4 × 8), the accelerations δu produces.
    accel_rows: SMatrix<f64, 4, MAX_MOTORS>,
    /// `δu` per unit of `(θ̈, φ̈, r̈3)` ([`Reference::accel`]): the least-norm
    /// right inverse of those rows of G (with ψ̈ = 0 where yaw is designed)
    /// over the remaining motors.
    accel_map: SMatrix<f64, MAX_MOTORS, 3>,
    /// Which of those rows are kept before the others (thrust, pitch, roll) and which is given up (yaw).
    yaw_controlled: bool,
    u_min: f64,
    u_max: f64,
    pub saturation: Saturation,
    yaw_authority: (f64, f64),
    /// 1 for the remaining motors, 0 for failed and absent ones.
    remaining_mask: MotorVector,
}

impl FeedbackLaw {
    /// `hold_one_sided_yaw`: when yaw can be accelerated one way only, hold it
    /// instead of feeding it back (the thesis's plain Theorem 8 does not).
    pub fn new(
        lin: &Linearization,
        gain: Gain,
        u_min: f64,
        u_max: f64,
        saturation: Saturation,
        hold_one_sided_yaw: bool,
    ) -> Self {
        let mut accel_rows = SMatrix::<f64, 4, MAX_MOTORS>::zeros();
        for (r, gi) in [3usize, 4, 5, 7].iter().enumerate() {
            for j in 0..MAX_MOTORS {
                accel_rows[(r, j)] = lin.g[(*gi, j)];
            }
        }
        let accel_map = accel_right_inverse(&accel_rows, &gain.remaining, gain.states.contains(&0));
        let gain_remaining = gain.remaining.clone();
        let mut law = FeedbackLaw {
            yaw_controlled: gain.states.contains(&0),
            gain,
            op: lin.op,
            accel_rows,
            accel_map,
            u_min,
            u_max,
            saturation,
            yaw_authority: (0.0, 0.0),
            remaining_mask: MotorVector::from_fn(|j, _| {
                if gain_remaining.contains(&j) {
                    1.0
                } else {
                    0.0
                }
            }),
        };
        law.yaw_authority = law.yaw_authority_range().unwrap_or((0.0, 0.0));
        if hold_one_sided_yaw && law.yaw_controlled && law.yaw_is_one_sided() {
            // Spending a one-sided yaw authority starts a yaw rate nothing can stop:
            // hold yaw, do not correct it.
            law.yaw_controlled = false;
            for c in [0usize, 3] {
                for j in 0..MAX_MOTORS {
                    law.gain.k[(j, c)] = 0.0;
                }
            }
        }
        law
    }

    /// The rows of G for ψ̈, θ̈, φ̈, r̈3: the accelerations a change of the
    /// inputs produces at the operating point (failed motors' columns zero).
    pub fn accel_rows(&self) -> &SMatrix<f64, 4, MAX_MOTORS> {
        &self.accel_rows
    }

    /// The input limits the law keeps (rpm²).
    pub fn limits(&self) -> (f64, f64) {
        (self.u_min, self.u_max)
    }

    /// Smallest and largest yaw acceleration (rad/s²) the limits allow with
    /// thrust, pitch and roll held at the operating point.
    pub fn yaw_authority(&self) -> (f64, f64) {
        self.yaw_authority
    }

    /// Can yaw be accelerated one way only (e.g. hexa with motor 1 failed,
    /// where hover forces u4 = 0)? Then yaw is held, not fed back.
    pub fn yaw_is_one_sided(&self) -> bool {
        let (lo, hi) = self.yaw_authority;
        let scale = hi.abs().max(lo.abs()).max(1e-12);
        lo > -1e-6 * scale || hi < 1e-6 * scale
    }

    /// Does the law feed yaw back?
    pub fn yaw_controlled(&self) -> bool {
        self.yaw_controlled
    }

    fn yaw_authority_range(&self) -> Option<(f64, f64)> {
        use microlp::OptimizationDirection::{Maximize, Minimize};
        let lo = self.extreme_acceleration(0, &[1, 2, 3], Minimize)?;
        let hi = self.extreme_acceleration(0, &[1, 2, 3], Maximize)?;
        Some((lo, hi))
    }

    /// The extreme of acceleration row `row` (0 ψ̈, 1 θ̈, 2 φ̈, 3 r̈3) that
    /// δu within the limits around the operating point reaches with the rows
    /// `held` kept at the operating point (a small LP; None if it fails).
    fn extreme_acceleration(
        &self,
        row: usize,
        held: &[usize],
        dir: microlp::OptimizationDirection,
    ) -> Option<f64> {
        self.extreme_acceleration_at(&self.op.u, row, held, dir)
    }

    /// [`FeedbackLaw::extreme_acceleration`] around the inputs `u0` instead of `u_op`.
    fn extreme_acceleration_at(
        &self,
        u0: &MotorVector,
        row: usize,
        held: &[usize],
        dir: microlp::OptimizationDirection,
    ) -> Option<f64> {
        use microlp::{ComparisonOp, Problem};
        let rem = &self.gain.remaining;
        let span = self.u_max - self.u_min;
        if !(span.is_finite() && span > 0.0) || rem.is_empty() {
            return None;
        }
        let solve = || {
            let mut lp = Problem::new(dir);
            let d: Vec<_> = rem
                .iter()
                .map(|&j| {
                    lp.add_var(
                        self.accel_rows[(row, j)] * span,
                        ((self.u_min - u0[j]) / span, (self.u_max - u0[j]) / span),
                    )
                })
                .collect();
            for &r in held {
                let coeffs: Vec<f64> = rem.iter().map(|&j| self.accel_rows[(r, j)]).collect();
                let s = coeffs.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                if s > 0.0 {
                    let expr: Vec<_> = d.iter().zip(&coeffs).map(|(&v, &c)| (v, c / s)).collect();
                    lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, 0.0);
                }
            }
            lp.solve().map(|sol| sol.objective()).ok()
        };
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve))
            .ok()
            .flatten()
    }

    /// The largest increase of the vertical acceleration r̈3 (m/s²) the
    /// limits allow from the operating point with pitch and roll held and yaw
    /// free (a small LP; None if it fails): the thrust the position loop may
    /// spend on tilting ([`crate::position`]).
    pub fn thrust_headroom(&self) -> Option<f64> {
        self.extreme_acceleration(3, &[1, 2], microlp::OptimizationDirection::Maximize)
    }

    /// The yaw acceleration ψ̈ (rad/s²) the operating point's inputs give
    /// (non-zero: the vehicle spins up, as type II does).
    pub fn yaw_acceleration_at_operating_point(&self) -> f64 {
        (0..MAX_MOTORS)
            .map(|j| self.accel_rows[(0, j)] * self.op.u[j] * self.remaining_mask[j])
            .sum()
    }

    /// Tilt directions (+θ̈, −θ̈, +φ̈, −φ̈) the limits do not
    /// allow at the operating point with thrust held and yaw free. Four
    /// directions that span the plane positively are enough: if the
    /// reachable (θ̈, φ̈) do not surround 0, one of them is out of reach.
    /// Non-empty means a tilt one way can never be taken back (e.g. hexa
    /// {1,2}: hover puts motors 4 and 5 at u_min) although Theorem 7 says
    /// controllable.
    pub fn unreachable_tilt_directions(&self) -> Vec<TiltDirection> {
        use microlp::OptimizationDirection::{Maximize, Minimize};
        let scale = |row: usize| {
            self.gain
                .remaining
                .iter()
                .fold(0.0f64, |m, &j| m.max(self.accel_rows[(row, j)].abs()))
                * (self.u_max - self.u_min)
        };
        let mut out = Vec::new();
        for (row, other, plus, minus) in [
            (
                1usize,
                2usize,
                TiltDirection::ThetaPositive,
                TiltDirection::ThetaNegative,
            ),
            (2, 1, TiltDirection::PhiPositive, TiltDirection::PhiNegative),
        ] {
            let eps = 1e-6 * scale(row).max(1e-300);
            let held = [other, 3];
            match self.extreme_acceleration(row, &held, Maximize) {
                Some(hi) if hi > eps => {}
                _ => out.push(plus),
            }
            match self.extreme_acceleration(row, &held, Minimize) {
                Some(lo) if lo < -eps => {}
                _ => out.push(minus),
            }
        }
        out
    }

    /// The largest tilt acceleration (rad/s²) reachable within the limits at
    /// the operating point in each direction +θ̈, −θ̈, +φ̈, −φ̈, with thrust
    /// and the other tilt row held and yaw free: the LPs of
    /// [`FeedbackLaw::unreachable_tilt_directions`], one per direction, on the
    /// rows of G (0 where a direction is out of reach or an LP fails). Their
    /// smallest is the operating point's tilt margin ([`multirotor_thesis::tilt_margin`]).
    pub fn tilt_reach(&self) -> [f64; 4] {
        use microlp::OptimizationDirection::{Maximize, Minimize};
        let reach = |row: usize, dir, sign: f64| {
            self.extreme_acceleration(row, &[3 - row, 3], dir)
                .map_or(0.0, |a| (sign * a).max(0.0))
        };
        [
            reach(1, Maximize, 1.0),
            reach(1, Minimize, -1.0),
            reach(2, Maximize, 1.0),
            reach(2, Minimize, -1.0),
        ]
    }

    /// [`FeedbackLaw::tilt_reach`] around `scale · u_op`: the operating point
    /// of the same attitude change with the thrust `scale` times the
    /// operating point's (the torque rows are linear in u, so `scale · u_op`
    /// still balances them). A hover tilted by δ and holding its altitude
    /// needs `scale = 1/cos δ` ([`crate::position::tilt_limit_from_margin`]).
    /// A point beyond the limits reaches nothing (0).
    pub fn tilt_reach_scaled(&self, scale: f64) -> [f64; 4] {
        use microlp::OptimizationDirection::{Maximize, Minimize};
        let u0 = self.op.u * scale;
        if self
            .gain
            .remaining
            .iter()
            .any(|&j| u0[j] > self.u_max || u0[j] < self.u_min)
        {
            return [0.0; 4];
        }
        let reach = |row: usize, dir, sign: f64| {
            self.extreme_acceleration_at(&u0, row, &[3 - row, 3], dir)
                .map_or(0.0, |a| (sign * a).max(0.0))
        };
        [
            reach(1, Maximize, 1.0),
            reach(1, Minimize, -1.0),
            reach(2, Maximize, 1.0),
            reach(2, Minimize, -1.0),
        ]
    }

    /// `δu = −K δX` (Theorem 8) for a linearized state error.
    pub fn delta_u(&self, dx: &SMatrix<f64, NX, 1>) -> MotorVector {
        // the rows of the remaining motors (the others are zero), each summed
        // in the column order of the product K δX
        let mut du = MotorVector::zeros();
        for &j in &self.gain.remaining {
            let mut sum = 0.0;
            for c in 0..NX {
                sum += self.gain.k[(j, c)] * dx[c];
            }
            du[j] = -sum;
        }
        du
    }

    /// The command for a plant state, with the altitude reference `r3_ref`, `ṙ3_ref`.
    pub fn command(&self, s: &StateVector, r3_ref: f64, r3dot_ref: f64) -> Command {
        self.command_to(s, &Reference::altitude(r3_ref, r3dot_ref))
    }

    /// The command for a plant state and a reference: the operating point's
    /// attitude plus the reference's tilt offsets (the position loop's,
    /// [`crate::position`]) and the altitude reference.
    pub fn command_to(&self, s: &StateVector, reference: &Reference) -> Command {
        let mut dx = self.op.delta(s, reference.r3, reference.r3_dot);
        for i in 0..2 {
            dx[1 + i] -= reference.tilt[i];
            dx[4 + i] -= reference.tilt_rate[i];
        }
        if reference.psi != 0.0 || reference.psi_dot != 0.0 {
            dx[0] = multirotor_thesis::linearize::wrap_angle(dx[0] - reference.psi);
            dx[3] -= reference.psi_dot;
        }
        if !self.gain.altitude_hold {
            dx[6] = 0.0;
            dx[7] = 0.0;
        }
        let mut du = self.delta_u(&dx);
        if reference.accel != [0.0; 3] {
            let mut a = reference.accel;
            if !self.gain.altitude_hold {
                a[2] = 0.0;
            }
            du += self.accel_map * nalgebra::Vector3::from(a);
        }
        let u = self.op.u + du;
        let rem = &self.gain.remaining;
        let eps = 1e-9 * self.u_max.abs().max(1.0);
        let inside = rem
            .iter()
            .all(|&j| u[j] >= self.u_min - eps && u[j] <= self.u_max + eps);
        if inside {
            let mut u = u;
            for &j in rem {
                u[j] = u[j].clamp(self.u_min, self.u_max);
            }
            return Command {
                u: self.zero_failed(u),
                saturated: false,
                degraded: false,
            };
        }
        let u = match self.saturation {
            Saturation::Clamp => None,
            Saturation::Prioritized => self
                .active_set(&du, true)
                .or_else(|| self.active_set(&du, false))
                .or_else(|| self.prioritized(&du)),
        }
        .unwrap_or_else(|| {
            let mut c = u;
            for &j in rem {
                c[j] = c[j].clamp(self.u_min, self.u_max);
            }
            c
        });
        let u = self.zero_failed(u);
        Command {
            degraded: !self.priority_rows_met(&(u - self.op.u), &du),
            u,
            saturated: true,
        }
    }

    /// The acceleration changes the redistribution must deliver for a wanted δu:
    /// `P δu`, except that without altitude hold the thrust change K happens to
    /// ask for is no goal (the thesis's 6-state K moves thrust by tens of newtons):
    /// the feed-forward thrust is kept instead.
    fn targets(&self, wanted: &MotorVector) -> [f64; 4] {
        let mut t = [0.0; 4];
        for (r, v) in t.iter_mut().enumerate() {
            *v = self.accel_rows.row(r).transpose().dot(wanted);
        }
        if !self.gain.altitude_hold {
            t[3] = 0.0;
        }
        t
    }

    /// Do `got` and `wanted` input changes give the same thrust, pitch and roll
    /// accelerations (to 0.1 % of what was asked, or 1e-6 of the row's scale)?
    pub fn priority_rows_met(&self, got: &MotorVector, wanted: &MotorVector) -> bool {
        let targets = self.targets(wanted);
        (1..4).all(|r| {
            let row = self.accel_rows.row(r);
            let a = row.transpose().dot(got);
            let b = targets[r];
            let scale = row.amax() * self.u_max.abs().min(1e12);
            (a - b).abs() <= 1e-3 * b.abs() + 1e-6 * scale
        })
    }

    fn zero_failed(&self, u: MotorVector) -> MotorVector {
        u.component_mul(&self.remaining_mask)
    }

    /// Fast redistribution by an active set: keep the rows asked for (yaw too
    /// when `with_yaw`) exactly, stay as close to δu as possible, and fix the
    /// motor that leaves its limits the most at that limit until none does.
    /// None if the rows cannot be met within the limits.
    fn active_set(&self, du: &MotorVector, with_yaw: bool) -> Option<MotorVector> {
        let rem = &self.gain.remaining;
        let rows: &[usize] = if with_yaw && self.yaw_controlled {
            &[0, 1, 2, 3]
        } else {
            &[1, 2, 3]
        };
        let nr = rows.len();
        // row-normalized priority rows and their targets
        let mut p = SMatrix::<f64, 4, MAX_MOTORS>::zeros();
        let mut target = [0.0f64; 4];
        let wanted = self.targets(du);
        for (r, &i) in rows.iter().enumerate() {
            let s = self.accel_rows.row(i).amax();
            if s == 0.0 {
                return None;
            }
            for j in 0..MAX_MOTORS {
                p[(r, j)] = self.accel_rows[(i, j)] / s;
            }
            target[r] = wanted[i] / s;
        }
        let mut fixed = [false; MAX_MOTORS];
        let mut d = *du;
        for _ in 0..=rem.len() {
            // residual of the rows with the fixed motors at their bounds and the free at δu
            let mut resid = [0.0f64; 4];
            for r in 0..nr {
                resid[r] = target[r]
                    - (0..MAX_MOTORS)
                        .filter(|&j| rem.contains(&j))
                        .map(|j| p[(r, j)] * if fixed[j] { d[j] } else { du[j] })
                        .sum::<f64>();
            }
            // min-norm correction over the free motors: δ = P_Fᵀ (P_F P_Fᵀ)⁻¹ resid
            let mut gram = nalgebra::Matrix4::<f64>::identity();
            for a in 0..nr {
                for b in 0..nr {
                    gram[(a, b)] = rem
                        .iter()
                        .filter(|&&j| !fixed[j])
                        .map(|&j| p[(a, j)] * p[(b, j)])
                        .sum();
                }
            }
            let rhs = nalgebra::Vector4::new(resid[0], resid[1], resid[2], resid[3]);
            let lambda = gram.cholesky()?.solve(&rhs);
            let mut worst: Option<(usize, f64, f64)> = None;
            for &j in rem {
                if fixed[j] {
                    continue;
                }
                let corr: f64 = (0..nr).map(|r| p[(r, j)] * lambda[r]).sum();
                d[j] = du[j] + corr;
                let (lo, hi) = (self.u_min - self.op.u[j], self.u_max - self.op.u[j]);
                let (excess, bound) = if d[j] < lo {
                    (lo - d[j], lo)
                } else if d[j] > hi {
                    (d[j] - hi, hi)
                } else {
                    (0.0, 0.0)
                };
                if excess > 1e-9 * self.u_max.abs().max(1.0) && worst.is_none_or(|w| excess > w.1) {
                    worst = Some((j, excess, bound));
                }
            }
            match worst {
                None => {
                    let mut u = self.op.u + d;
                    for &j in rem {
                        u[j] = u[j].clamp(self.u_min, self.u_max);
                    }
                    return Some(u);
                }
                Some((j, _, bound)) => {
                    fixed[j] = true;
                    d[j] = bound;
                    if rem.iter().filter(|&&k| !fixed[k]).count() < nr {
                        return None;
                    }
                }
            }
        }
        None
    }

    /// Minimize the weighted L1 error of the accelerations δu asked for —
    /// thrust, pitch, roll weighted 10⁴ over yaw — within the limits, with a
    /// small pull towards δu itself so the choice is unique and smooth.
    fn prioritized(&self, du: &MotorVector) -> Option<MotorVector> {
        use microlp::{ComparisonOp, OptimizationDirection, Problem};
        let rem = &self.gain.remaining;
        let span = self.u_max - self.u_min;
        if !(span.is_finite() && span > 0.0) {
            return None;
        }
        let solve = || {
            let mut lp = Problem::new(OptimizationDirection::Minimize);
            // d_j = δu_j / span within the limits
            let d: Vec<_> = rem
                .iter()
                .map(|&j| {
                    lp.add_var(
                        0.0,
                        (
                            (self.u_min - self.op.u[j]) / span,
                            (self.u_max - self.op.u[j]) / span,
                        ),
                    )
                })
                .collect();
            // the order PX4's desaturation keeps: pitch and roll first, then
            // thrust, then yaw (weights 1e4, 1e2, 1 on the row errors)
            for (r, weight) in [(0usize, 1.0), (1, 1e4), (2, 1e4), (3, 1e2)] {
                if r == 0 && !self.yaw_controlled {
                    continue;
                }
                let row: Vec<f64> = rem
                    .iter()
                    .map(|&j| self.accel_rows[(r, j)] * span)
                    .collect();
                let s = row.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                if s == 0.0 {
                    continue;
                }
                let target: f64 = rem
                    .iter()
                    .map(|&j| self.accel_rows[(r, j)] * du[j])
                    .sum::<f64>()
                    / s;
                let ep = lp.add_var(weight, (0.0, f64::INFINITY));
                let em = lp.add_var(weight, (0.0, f64::INFINITY));
                let mut expr: Vec<_> = d.iter().zip(&row).map(|(&v, &c)| (v, c / s)).collect();
                expr.push((ep, -1.0));
                expr.push((em, 1.0));
                lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, target);
            }
            for (k, &j) in rem.iter().enumerate() {
                let p = lp.add_var(1e-3, (0.0, f64::INFINITY));
                let m = lp.add_var(1e-3, (0.0, f64::INFINITY));
                lp.add_constraint(
                    [(d[k], 1.0), (p, -1.0), (m, 1.0)],
                    ComparisonOp::Eq,
                    du[j] / span,
                );
            }
            lp.solve()
                .map(|sol| d.iter().map(|&v| *sol.var_value(v)).collect::<Vec<f64>>())
        };
        let d = std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve))
            .ok()?
            .ok()?;
        let mut u = self.op.u;
        for (k, &j) in rem.iter().enumerate() {
            u[j] = (self.op.u[j] + d[k] * span).clamp(self.u_min, self.u_max);
        }
        Some(u)
    }
}

/// The least-norm `δu` over the remaining motors per unit of `(θ̈, φ̈, r̈3)`
/// (rows 1, 2, 3 of `accel_rows`), with ψ̈ (row 0) held at 0 when
/// `hold_yaw`: `M = Pᵀ (P Pᵀ)⁻¹` on the row-normalized rows `P`. A zero map
/// when the rows are dependent over the remaining motors.
fn accel_right_inverse(
    accel_rows: &SMatrix<f64, 4, MAX_MOTORS>,
    remaining: &[usize],
    hold_yaw: bool,
) -> SMatrix<f64, MAX_MOTORS, 3> {
    let rows: Vec<usize> = if hold_yaw {
        vec![0, 1, 2, 3]
    } else {
        vec![1, 2, 3]
    };
    let n = rows.len();
    let scale: Vec<f64> = rows
        .iter()
        .map(|&r| {
            remaining
                .iter()
                .fold(0.0f64, |m, &j| m.max(accel_rows[(r, j)].abs()))
        })
        .collect();
    let mut map = SMatrix::<f64, MAX_MOTORS, 3>::zeros();
    if scale.iter().any(|&s| s.is_nan() || s <= 0.0) || remaining.len() < n {
        return map;
    }
    let p = nalgebra::DMatrix::from_fn(n, remaining.len(), |a, k| {
        accel_rows[(rows[a], remaining[k])] / scale[a]
    });
    let Some(gram_inv) = (&p * p.transpose()).try_inverse() else {
        return map;
    };
    let right = p.transpose() * gram_inv;
    // the columns of (θ̈, φ̈, r̈3), undoing the row scaling
    let off = n - 3;
    for (k, &j) in remaining.iter().enumerate() {
        for c in 0..3 {
            map[(j, c)] = right[(k, off + c)] / scale[off + c];
        }
    }
    map
}
