//! Upset recovery: a nonlinear reduced-attitude law for states far from the
//! operating point, where Theorem 8's linear law is not trusted, with the
//! hand-back to it (docs/recovery.md).
//!
//! Theorem 8 stabilizes the operating point locally (Hartman–Grobman); far
//! from it, with the motors saturated, the linear law can hold the vehicle in
//! a tumble for ever. Outside the region where the linear law is trusted
//! ([`RecoveryBounds`]: the tilt of the thrust axis from the operating
//! point's, and the body rates across it) this law flies instead:
//!
//! - **reduced attitude** [BHD13], [CSM11]: only the direction of the thrust
//!   axis body E3 is controlled, not the heading. With `n` the wanted thrust
//!   direction in body axes, the tilt error is the angle α between E3 and n
//!   about the axis `k = E3 × n/|E3 × n|` (upside down: about the axis the
//!   body already turns about, else E1). A cascade gives the wanted body
//!   angular acceleration across the thrust axis,
//!   `ω̇_xy = k_rate (min(k_att α, ω_max) k_xy − Ω_xy)`, and Euler's equations
//!   turn it into a torque (`τ = Î ω̇ + Ω × ÎΩ`, the gyroscopic term included,
//!   which is what brings back a spinning type II vehicle [SFS20]);
//! - **yaw is given up**: in type II it is not controlled at all; in type I
//!   its rate is damped with the lowest priority;
//! - **thrust**: the vertical acceleration towards the altitude reference,
//!   bounded, divided by cos(tilt) while the thrust axis is within 60° of
//!   vertical and faded to zero as it turns further (upside down no thrust
//!   can hold altitude, so none is asked for beyond what the torques need);
//! - **allocation within `[u_min, u_max]`** over every remaining motor, tilt
//!   before thrust before yaw: a box-constrained least squares
//!   ([`box_least_squares`]) with row weights 1 (tilt, rad/s²), 10⁻² (thrust,
//!   m/s²) and 10⁻³ (yaw, rad/s²), so that a shortfall of 1 rad/s² in tilt
//!   costs as much as 100 m/s² of thrust.
//!
//! The mode engages when a bound is exceeded and hands back to Theorem 8's
//! K only once the state is well inside (hysteresis); at the hand-back the
//! linear law holds the heading it finds (Z and Y do not depend on ψ, so
//! moving ψ_op changes nothing else).
//!
//! [BHD13] D. Brescianini, M. Hehn, R. D'Andrea, "Nonlinear quadrocopter
//! attitude control", Technical report, ETH Zürich, 2013, doi:10.3929/ethz-a-009970340.
//! [CSM11] N. A. Chaturvedi, A. K. Sanyal, N. H. McClamroch, "Rigid-body
//! attitude control", IEEE Control Systems Magazine 31(3), 2011, pp. 30–51.
//! [SFS20] S. Sun, M. Baert, B. Strack van Schijndel, C. de Visser, "Upset
//! recovery control for quadrotors subjected to a complete rotor failure from
//! large initial disturbances", IEEE ICRA 2020, arXiv:2002.09425.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::feedback::{Command, FeedbackLaw};
use multirotor_thesis::dynamics::Dynamics;
use multirotor_thesis::frame::{MotorVector, MAX_MOTORS};
use multirotor_thesis::kinematics::{b_matrix, body_rate_matrix};

/// Where the linear law is trusted, with hysteresis: recovery engages when
/// either quantity exceeds its `enter` bound and hands back when both are
/// below their `exit` bounds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecoveryBounds {
    /// Tilt of the thrust axis from the operating point's (rad).
    pub tilt_enter: f64,
    pub tilt_exit: f64,
    /// Body rates across the thrust axis, |(p, q) − (p, q)_op| (rad/s).
    pub rate_enter: f64,
    pub rate_exit: f64,
}

impl Default for RecoveryBounds {
    /// Enter beyond 0.6 rad (34°) or 4 rad/s; hand back below 0.15 rad and
    /// 1 rad/s (docs/recovery.md says why).
    fn default() -> Self {
        RecoveryBounds {
            tilt_enter: 0.6,
            tilt_exit: 0.15,
            rate_enter: 4.0,
            rate_exit: 1.0,
        }
    }
}

/// Gains of the reduced-attitude law and its thrust.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecoveryGains {
    /// Tilt error → wanted rate across the thrust axis (1/s).
    pub k_att: f64,
    /// Largest wanted rate across the thrust axis (rad/s).
    pub max_rate: f64,
    /// Rate error → angular acceleration (1/s).
    pub k_rate: f64,
    /// Yaw-rate damping (1/s), type I only.
    pub k_yaw: f64,
    /// Altitude and vertical-speed gains of the vertical acceleration (1/s², 1/s).
    pub k_z: f64,
    pub k_vz: f64,
    /// Bounds on the vertical acceleration asked for (m/s²), down and up.
    pub a_down: f64,
    pub a_up: f64,
}

impl Default for RecoveryGains {
    /// k_att 5 and k_rate 20 (a critically damped tilt, ω_n = 10 rad/s, below
    /// the linear law's −20/−10 and slow enough for the 30 ms motor lag),
    /// at most 12 rad/s towards the target; yaw rate damped at 2/s; altitude
    /// 1/s², 2/s, vertical acceleration within [−0.5 g, 1 g].
    fn default() -> Self {
        RecoveryGains {
            k_att: 5.0,
            max_rate: 12.0,
            k_rate: 20.0,
            k_yaw: 2.0,
            k_z: 1.0,
            k_vz: 2.0,
            a_down: 0.5 * multirotor_thesis::frame::G,
            a_up: multirotor_thesis::frame::G,
        }
    }
}

/// How recovery is set up (`Scenario::recovery`, the stabilizer's `recovery` parameter).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct RecoveryConfig {
    pub bounds: RecoveryBounds,
    pub gains: RecoveryGains,
}

/// The attitude and vertical motion the law needs, in any chart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Upset {
    /// B (body → world).
    pub rotation: Matrix3<f64>,
    /// Ω = (p, q, r) (rad/s).
    pub body_rates: Vector3<f64>,
    /// ψ of the Euler view (rad): the heading the linear law holds after a hand-back.
    pub psi: f64,
    pub r3: f64,
    pub r3dot: f64,
}

impl Upset {
    /// From a unit quaternion `[w, x, y, z]` (normalized here), body rates,
    /// ψ and the vertical position and speed (a state message). None if the
    /// quaternion is not finite or is zero.
    pub fn new(q: [f64; 4], body_rates: [f64; 3], psi: f64, r3: f64, r3dot: f64) -> Option<Self> {
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        let rest = [psi, r3, r3dot];
        let finite = q
            .iter()
            .chain(&body_rates)
            .chain(&rest)
            .all(|v| v.is_finite());
        if !(n > 1e-6 && finite) {
            return None;
        }
        Some(Upset {
            rotation: multirotor_thesis::kinematics::rotation(&q.map(|c| c / n)),
            body_rates: Vector3::from(body_rates),
            psi,
            r3,
            r3dot,
        })
    }
    /// From the Euler angles and rates of a 12-state.
    pub fn of_euler(s: &multirotor_thesis::dynamics::StateVector) -> Self {
        Upset {
            rotation: b_matrix(&Vector3::new(s[0], s[1], s[2])),
            body_rates: body_rate_matrix(s[1], s[2]) * Vector3::new(s[3], s[4], s[5]),
            psi: s[0],
            r3: s[8],
            r3dot: s[11],
        }
    }
}

/// A change of mode, for the log.
#[derive(Debug, Clone, PartialEq)]
pub enum Transition {
    /// Recovery engaged, and why.
    Entered(String),
    /// Handed back to the linear law, after `duration` s.
    Exited { duration: f64 },
}

/// The nonlinear law for one fault set and operating point (module docs).
#[derive(Debug, Clone)]
pub struct RecoveryLaw {
    cfg: RecoveryConfig,
    remaining: Vec<usize>,
    /// Angular accelerations of body x, y, z (rad/s² per rpm², Î⁻¹ S_rot) and
    /// the thrust acceleration (m/s² per rpm², k_F/m), failed columns zero.
    rows: SMatrix<f64, 4, MAX_MOTORS>,
    inertia: Vector3<f64>,
    g: f64,
    u_min: f64,
    u_max: f64,
    /// The operating point's thrust axis, in world axes at ψ = 0.
    axis_op: Vector3<f64>,
    /// The operating point's body rates (rad/s): ψ̇* about it when spinning.
    rates_op: Vector3<f64>,
    u_op: MotorVector,
    /// Yaw rate damped (type I with yaw fed back), else given up.
    yaw_damped: bool,
    /// [`RecoveryLaw::surely_inside_entry`]'s bounds: the smallest `B₃₃`
    /// (None: none is small enough) and the largest squared rate across the
    /// thrust axis that are surely inside the entry bounds.
    entry_b33: Option<f64>,
    entry_rate_sq: f64,
}

/// The margin (rad) [`RecoveryLaw::surely_inside_entry`] keeps from the
/// entry tilt: more than the rounding of `acos` near 0 (√ε ≈ 1.5·10⁻⁸).
const ENTRY_TILT_MARGIN: f64 = 1e-6;

impl RecoveryLaw {
    /// For the dynamics (fault set, limits) and the linear law it backs up.
    pub fn new(dynamics: &Dynamics, law: &FeedbackLaw, cfg: RecoveryConfig) -> Self {
        let inertia = dynamics.frame().inertia();
        let p = dynamics.frame().params();
        let mut rows = SMatrix::<f64, 4, MAX_MOTORS>::zeros();
        let s_rot = dynamics.s_rot();
        let thrust = dynamics.thrust_row();
        for j in 0..MAX_MOTORS {
            for i in 0..3 {
                rows[(i, j)] = s_rot[(i, j)] / inertia[i];
            }
            rows[(3, j)] = thrust[j] / p.mass;
        }
        let op = law.op;
        let axis_op = b_matrix(&Vector3::new(0.0, op.x[1], op.x[2])) * Vector3::z();
        let rates_op = body_rate_matrix(op.x[1], op.x[2]) * Vector3::from(op.xdot);
        RecoveryLaw {
            remaining: dynamics.fault_set().remaining_motors(),
            rows,
            inertia,
            g: p.g,
            u_min: p.u_min,
            u_max: p.u_max,
            axis_op,
            rates_op,
            u_op: op.u,
            yaw_damped: law.yaw_controlled(),
            entry_b33: {
                let room =
                    cfg.bounds.tilt_enter - axis_op[2].clamp(-1.0, 1.0).acos() - ENTRY_TILT_MARGIN;
                (room > 0.0).then(|| room.cos())
            },
            entry_rate_sq: (cfg.bounds.rate_enter * (1.0 - 1e-9)).powi(2),
            cfg,
        }
    }

    /// Whether an upset is surely inside both entry bounds, without
    /// [`RecoveryLaw::errors`]' heading, `acos` and `hypot`: the angle
    /// between body E3 and the wanted axis is at most body E3's tilt from
    /// the vertical, `acos B₃₃`, plus the wanted axis's (the operating
    /// point's whatever the heading) — the triangle inequality on the sphere
    /// — and the rate across the thrust axis is compared squared. Kept a
    /// margin from the bounds, so that where this says yes `errors` says
    /// inside too.
    pub fn surely_inside_entry(&self, x: &Upset) -> bool {
        let dw = x.body_rates - self.rates_op;
        let inside_rate = dw[0] * dw[0] + dw[1] * dw[1] < self.entry_rate_sq;
        inside_rate && self.entry_b33.is_some_and(|c| x.rotation[(2, 2)] > c)
    }

    /// The wanted thrust direction in world axes: the operating point's,
    /// turned to the current heading.
    fn wanted_axis(&self, x: &Upset) -> Vector3<f64> {
        let b = &x.rotation;
        let heading = b[(1, 0)].atan2(b[(0, 0)]);
        multirotor_thesis::kinematics::r_psi(heading) * self.axis_op
    }

    /// Tilt of the thrust axis from the wanted one (rad) and the body rates
    /// across it relative to the operating point's (rad/s).
    pub fn errors(&self, x: &Upset) -> (f64, f64) {
        let e3 = x.rotation * Vector3::z();
        let tilt = e3.dot(&self.wanted_axis(x)).clamp(-1.0, 1.0).acos();
        let dw = x.body_rates - self.rates_op;
        (tilt, dw[0].hypot(dw[1]))
    }

    /// The motor command (rpm²) for an upset, with the altitude reference.
    pub fn command(&self, x: &Upset, r3_ref: f64, r3dot_ref: f64) -> Command {
        let c = &self.cfg.gains;
        let omega = x.body_rates;
        // wanted thrust direction in body axes
        let n = x.rotation.transpose() * self.wanted_axis(x);
        let a = Vector3::new(-n[1], n[0], 0.0); // E3 × n
        let s = a.norm();
        let alpha = s.atan2(n[2]);
        let k = if s > 1e-9 {
            a / s
        } else if n[2] > 0.0 {
            Vector3::zeros()
        } else {
            // upside down: turn on about the axis the body already turns about
            let w = Vector3::new(omega[0], omega[1], 0.0);
            if w.norm() > 0.1 {
                w / w.norm()
            } else {
                Vector3::x()
            }
        };
        let rate_cmd = k * (c.k_att * alpha).min(c.max_rate) + self.rates_op;
        let mut wdot = Vector3::new(
            c.k_rate * (rate_cmd[0] - omega[0]),
            c.k_rate * (rate_cmd[1] - omega[1]),
            -c.k_yaw * (omega[2] - self.rates_op[2]),
        );
        // Euler's equations: the gyroscopic term the motors must also supply
        let gyro = omega.cross(&self.inertia.component_mul(&omega));
        wdot += gyro.component_div(&self.inertia);
        // thrust: the vertical acceleration, faded out beyond 60° of tilt
        let cz = x.rotation[(2, 2)];
        let a_z =
            (c.k_z * (r3_ref - x.r3) + c.k_vz * (r3dot_ref - x.r3dot)).clamp(-c.a_down, c.a_up);
        let fade = if cz > 0.0 {
            cz / (cz * cz).max(0.25)
        } else {
            0.0
        };
        let thrust_acc = (self.g + a_z) * fade;
        let targets = [wdot[0], wdot[1], wdot[2], thrust_acc];
        let weights = [1.0, 1.0, if self.yaw_damped { 1e-3 } else { 0.0 }, 1e-2];
        let u = self.allocate(&targets, &weights);
        let tol = 1e-6 * (self.u_max - self.u_min).abs().min(1e12);
        let saturated = self
            .remaining
            .iter()
            .any(|&j| u[j] <= self.u_min + tol || u[j] >= self.u_max - tol);
        Command {
            u,
            saturated,
            degraded: false,
        }
    }

    /// Motor inputs within the limits that meet the weighted targets best
    /// (module docs), nearest the operating point's inputs among equals.
    fn allocate(&self, targets: &[f64; 4], weights: &[f64; 4]) -> MotorVector {
        if targets.iter().any(|t| !t.is_finite()) {
            // rates beyond any number (a bad state): the operating point's inputs
            return self.u_op;
        }
        let m = self.remaining.len();
        let span = (self.u_max - self.u_min).max(1e-300);
        // variables d_j = (u_j − u_min)/span ∈ [0, 1]
        let mut h = SMatrix::<f64, MAX_MOTORS, MAX_MOTORS>::zeros();
        let mut g = SVector::<f64, MAX_MOTORS>::zeros();
        let reg = 1e-8;
        for i in 0..4 {
            let w2 = weights[i] * weights[i];
            if w2 == 0.0 {
                continue;
            }
            let resid0 = targets[i]
                - self
                    .remaining
                    .iter()
                    .map(|&j| self.rows[(i, j)] * self.u_min)
                    .sum::<f64>();
            for (a, &ja) in self.remaining.iter().enumerate() {
                let ra = self.rows[(i, ja)] * span;
                g[a] -= w2 * ra * resid0;
                for (b, &jb) in self.remaining.iter().enumerate() {
                    h[(a, b)] += w2 * ra * self.rows[(i, jb)] * span;
                }
            }
        }
        let mut d_ref = SVector::<f64, MAX_MOTORS>::zeros();
        for (a, &j) in self.remaining.iter().enumerate() {
            d_ref[a] = ((self.u_op[j] - self.u_min) / span).clamp(0.0, 1.0);
            h[(a, a)] += reg;
            g[a] -= reg * d_ref[a];
        }
        let d = box_least_squares(&h, &g, m, &d_ref);
        if d.iter().take(m).any(|v| !v.is_finite()) {
            return self.u_op;
        }
        let mut u = MotorVector::zeros();
        for (a, &j) in self.remaining.iter().enumerate() {
            u[j] = (self.u_min + d[a] * span).clamp(self.u_min, self.u_max);
        }
        u
    }
}

/// Minimize `½ dᵀ H d + gᵀ d` over the first `m` variables within [0, 1]
/// (H symmetric positive definite on them) by a primal active set,
/// starting from `start` (clamped). Small (m ≤ 8): one Cholesky per iteration.
pub fn box_least_squares(
    h: &SMatrix<f64, MAX_MOTORS, MAX_MOTORS>,
    g: &SVector<f64, MAX_MOTORS>,
    m: usize,
    start: &SVector<f64, MAX_MOTORS>,
) -> SVector<f64, MAX_MOTORS> {
    let mut d = start.map(|v| v.clamp(0.0, 1.0));
    // fixed[j]: held at its bound
    let mut fixed = [false; MAX_MOTORS];
    for _ in 0..(4 * m + 4) {
        // solve for the free variables with the fixed ones where they are
        let mut hh = SMatrix::<f64, MAX_MOTORS, MAX_MOTORS>::identity();
        let mut rhs = SVector::<f64, MAX_MOTORS>::zeros();
        for a in 0..m {
            if fixed[a] {
                rhs[a] = d[a];
                continue;
            }
            rhs[a] = -g[a];
            for b in 0..m {
                if fixed[b] {
                    rhs[a] -= h[(a, b)] * d[b];
                } else {
                    hh[(a, b)] = h[(a, b)];
                }
            }
        }
        let Some(ch) = hh.cholesky() else {
            return d;
        };
        let target = ch.solve(&rhs);
        // the largest step towards it that stays within the box
        let mut t = 1.0f64;
        let mut block = None;
        for a in 0..m {
            if fixed[a] {
                continue;
            }
            let step = target[a] - d[a];
            if target[a] < 0.0 && step < 0.0 {
                let ta = (0.0 - d[a]) / step;
                if ta < t {
                    t = ta;
                    block = Some((a, 0.0));
                }
            } else if target[a] > 1.0 && step > 0.0 {
                let ta = (1.0 - d[a]) / step;
                if ta < t {
                    t = ta;
                    block = Some((a, 1.0));
                }
            }
        }
        for a in 0..m {
            if !fixed[a] {
                d[a] += t.max(0.0) * (target[a] - d[a]);
            }
        }
        if let Some((a, bound)) = block {
            d[a] = bound;
            fixed[a] = true;
            continue;
        }
        // at the free optimum: release a fixed variable whose multiplier has the wrong sign
        let grad = h * d + g;
        let mut worst: Option<(usize, f64)> = None;
        for a in 0..m {
            if !fixed[a] {
                continue;
            }
            // at 0 the gradient must be ≥ 0, at 1 ≤ 0
            let wrong = if d[a] <= 0.0 { -grad[a] } else { grad[a] };
            if wrong > 1e-12 * (1.0 + h[(a, a)]) && worst.is_none_or(|w| wrong > w.1) {
                worst = Some((a, wrong));
            }
        }
        match worst {
            Some((a, _)) => fixed[a] = false,
            None => return d,
        }
    }
    d
}

/// The recovery mode of one stabilizer: the law, the monitor with its
/// hysteresis, and whether it flies now.
#[derive(Debug, Clone)]
pub struct Recovery {
    pub law: RecoveryLaw,
    recovering: bool,
    reason: String,
    since: f64,
}

impl Recovery {
    pub fn new(law: RecoveryLaw) -> Self {
        Recovery {
            law,
            recovering: false,
            reason: String::new(),
            since: 0.0,
        }
    }

    /// Carry on a recovery in progress under a new law (a new allocation
    /// arrived mid-recovery): still recovering, same reason and start.
    pub fn resume(&mut self, previous: &Recovery) {
        self.recovering = previous.recovering;
        self.reason = previous.reason.clone();
        self.since = previous.since;
    }

    /// Recovery flies now.
    pub fn recovering(&self) -> bool {
        self.recovering
    }
    /// Why it engaged (empty when not recovering).
    pub fn reason(&self) -> &str {
        if self.recovering {
            &self.reason
        } else {
            ""
        }
    }

    /// Update the mode at time `t` for an upset: engage beyond a bound, hand
    /// back inside both exit bounds (then the linear law `law` holds the
    /// heading it finds). Returns the change, if any.
    pub fn update(&mut self, t: f64, x: &Upset, law: &mut FeedbackLaw) -> Option<Transition> {
        if !self.recovering && self.law.surely_inside_entry(x) {
            // what the exact errors below would find, for less
            return None;
        }
        let b = &self.law.cfg.bounds;
        let (tilt, rate) = self.law.errors(x);
        if !self.recovering {
            let why = if tilt > b.tilt_enter {
                format!(
                    "tilt of the thrust axis {tilt:.3} rad > {} rad",
                    b.tilt_enter
                )
            } else if rate > b.rate_enter {
                format!(
                    "body rates across the thrust axis {rate:.3} rad/s > {} rad/s",
                    b.rate_enter
                )
            } else {
                return None;
            };
            self.recovering = true;
            self.reason = why.clone();
            self.since = t;
            return Some(Transition::Entered(why));
        }
        if tilt < b.tilt_exit && rate < b.rate_exit {
            self.recovering = false;
            // the heading is given up: the linear law holds the one it finds
            law.op.x[0] = x.psi;
            return Some(Transition::Exited {
                duration: t - self.since,
            });
        }
        None
    }

    /// Update at `t` and, while recovering, the recovery command.
    pub fn command(
        &mut self,
        t: f64,
        x: &Upset,
        law: &mut FeedbackLaw,
        r3_ref: f64,
        r3dot_ref: f64,
    ) -> (Option<Command>, Option<Transition>) {
        let change = self.update(t, x, law);
        let cmd = self
            .recovering
            .then(|| self.law.command(x, r3_ref, r3dot_ref));
        (cmd, change)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_least_squares_finds_the_constrained_optimum() {
        // ½|d − c|² with c outside the box: the clamp of c is optimal
        let h = SMatrix::<f64, MAX_MOTORS, MAX_MOTORS>::identity();
        let c = SVector::<f64, MAX_MOTORS>::from_fn(|j, _| {
            [1.5, -0.3, 0.4, 0.9, 2.0, -1.0, 0.5, 0.5]
                .get(j)
                .copied()
                .unwrap_or(0.0)
        });
        let d = box_least_squares(&h, &(-c), 8, &SVector::zeros());
        for a in 0..8 {
            assert!((d[a] - c[a].clamp(0.0, 1.0)).abs() < 1e-12, "{d}");
        }
        // coupled: min (d0 + d1 − 3)² + 1e-6 |d|²: both at 1
        let mut h = SMatrix::<f64, MAX_MOTORS, MAX_MOTORS>::zeros();
        h[(0, 0)] = 2.0 + 1e-6;
        h[(1, 1)] = 2.0 + 1e-6;
        h[(0, 1)] = 2.0;
        h[(1, 0)] = 2.0;
        let mut g = SVector::<f64, MAX_MOTORS>::zeros();
        g[0] = -6.0;
        g[1] = -6.0;
        let d = box_least_squares(&h, &g, 2, &SVector::zeros());
        assert!(
            (d[0] - 1.0).abs() < 1e-12 && (d[1] - 1.0).abs() < 1e-12,
            "{d}"
        );
        // (d0 − d1 − 0.5)² + 1e-6|d|², start at (1, 1): an interior line of optima, d0 − d1 = 0.5
        h[(0, 1)] = -2.0;
        h[(1, 0)] = -2.0;
        g[0] = -1.0;
        g[1] = 1.0;
        let mut start = SVector::<f64, MAX_MOTORS>::zeros();
        start[0] = 1.0;
        start[1] = 1.0;
        let d = box_least_squares(&h, &g, 2, &start);
        assert!((d[0] - d[1] - 0.5).abs() < 1e-5, "{d}");
    }
}
