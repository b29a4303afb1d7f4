//! Operating points with margin (beyond the thesis; docs/physics.md,
//! "Operating points with margin").
//!
//! An operating point `u` holds a flight state when it satisfies the kept
//! physical rows of the allocation, (4.42)–(4.50): the rows of `Z(η) S_rot`
//! (ψ̈, θ̈, φ̈ of (4.40), from the rows of `S_rot`, (3.32)–(3.41)) and the
//! vertical row `e3ᵀ B(x) S_tra / m` (thrust = weight for `c = 0`), with every
//! remaining motor within `[u_min, u_max]` and the failed ones at 0. Where the
//! remaining motors outnumber the rows, the thesis picks one point by the
//! rows of Q ((5.1)–(5.2)); any other point of the null space of the kept
//! rows holds the flight state as well. Yaw may be given up too: then the
//! yaw row is dropped and the vehicle spins about body E3 at the ψ̇* where
//! the drag balances the yaw torque ([`crate::dynamics::Dynamics::steady_yaw_rate`]).
//!
//! The *tilt margin* of a point is
//!
//! `margin(u) = min over d ∈ {+θ̈, −θ̈, +φ̈, −φ̈} of max { ±a_d · δu }`
//!
//! over the `δu` with `u + δu` within the limits that keep the thrust and the
//! other tilt row unchanged: the smallest tilt acceleration (rad/s²) the
//! feedback can still call for in each of the four directions. 0 means a tilt
//! one way can never be taken back (the hexa adjacent pairs: hover puts
//! motors 4 and 5 at u_min). Yaw is free in δu, also where the point keeps
//! yaw: the feedback gives yaw up before thrust, pitch and roll when the
//! limits bind (`multirotor_control::feedback::Saturation::Prioritized`), and
//! `multirotor_control::feedback::FeedbackLaw::unreachable_tilt_directions` asks the same
//! question of the linearization. (Holding yaw in δu as well would call even
//! hexa {1} margin 0: hover puts its motor 4 at u_min, so its yaw authority is
//! one-sided, yet its law holds every tilt; [`OperatingPoints::reach`] can
//! hold yaw to show it.)
//!
//! `margin` is concave on the set of static points (the optimum of an LP
//! whose constraints are linear in u), so a point in the relative interior
//! of that set has a margin whenever any point has one: the thesis's point can
//! have margin 0 while another has a margin only when a motor limit it sits
//! on is not forced by the rows (or when giving up yaw enlarges the set).
//!
//! The best point is one linear program: the unknowns are u (in the null
//! space of the kept rows, within the limits), one `δu_d` per direction and
//! the common margin t, maximized; a second LP then picks, among the points
//! with that margin, the one farthest from the limits (the smallest distance
//! first, then the sum of each motor's: no motor sits at a limit without need). Both are solved with `microlp` in variables
//! scaled to `[u_min, u_max] → [0, 1]`.

use nalgebra::SMatrix;

use crate::frame::{MotorVector, MAX_MOTORS};

/// A direction of tilt acceleration at the operating point (θ̈ or φ̈, either
/// sign), for [`OperatingPoints::reach`] and the feedback law's
/// `unreachable_tilt_directions`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TiltDirection {
    ThetaPositive,
    ThetaNegative,
    PhiPositive,
    PhiNegative,
}

impl TiltDirection {
    /// `+θ̈`, `−θ̈`, `+φ̈` or `−φ̈`.
    pub fn label(self) -> &'static str {
        match self {
            TiltDirection::ThetaPositive => "+θ̈",
            TiltDirection::ThetaNegative => "−θ̈",
            TiltDirection::PhiPositive => "+φ̈",
            TiltDirection::PhiNegative => "−φ̈",
        }
    }
}

/// The four directions in the order of [`TiltMargin::reach`].
pub const DIRECTIONS: [TiltDirection; 4] = [
    TiltDirection::ThetaPositive,
    TiltDirection::ThetaNegative,
    TiltDirection::PhiPositive,
    TiltDirection::PhiNegative,
];

/// (row of θ̈ or φ̈, sign) of a direction.
fn row_and_sign(d: TiltDirection) -> (usize, f64) {
    match d {
        TiltDirection::ThetaPositive => (1, 1.0),
        TiltDirection::ThetaNegative => (1, -1.0),
        TiltDirection::PhiPositive => (2, 1.0),
        TiltDirection::PhiNegative => (2, -1.0),
    }
}

/// An operating point and its tilt margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltMargin {
    /// The inputs (rpm²), failed motors 0.
    pub u: MotorVector,
    /// The smallest of the four reachable tilt accelerations (rad/s²).
    pub margin: f64,
    /// Whether the point keeps the yaw row (type I) or gives yaw up (spin).
    pub keeps_yaw: bool,
}

/// The static operating points of one flight state: the physical rows at its
/// attitude (ψ̈, θ̈, φ̈, vertical; per rpm², failed columns 0), their
/// right-hand side, the remaining motors and the limits.
#[derive(Debug, Clone, Copy)]
pub struct OperatingPoints<'a> {
    pub rows: &'a SMatrix<f64, 4, MAX_MOTORS>,
    pub b: [f64; 4],
    pub remaining: &'a [usize],
    pub u_min: f64,
    pub u_max: f64,
}

/// Normalized LP data: a row scaled to unit largest coefficient over the
/// remaining motors in `v = (u − u_min)/Δ` units.
struct ScaledRow {
    coeffs: Vec<f64>,
    /// The right-hand side for v: `(b − u_min Σ a_j) / s`.
    rhs: f64,
    /// `s = max |a_j| Δ` (rad/s² or m/s² per unit of v).
    scale: f64,
}

impl<'a> OperatingPoints<'a> {
    fn span(&self) -> Option<f64> {
        let d = self.u_max - self.u_min;
        (d.is_finite() && d > 0.0 && !self.remaining.is_empty()).then_some(d)
    }

    fn scaled(&self, r: usize, span: f64) -> ScaledRow {
        let raw: Vec<f64> = self
            .remaining
            .iter()
            .map(|&j| self.rows[(r, j)] * span)
            .collect();
        let s = raw.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let sum: f64 = self.remaining.iter().map(|&j| self.rows[(r, j)]).sum();
        if s == 0.0 {
            return ScaledRow {
                coeffs: raw,
                rhs: self.b[r] - self.u_min * sum,
                scale: 0.0,
            };
        }
        ScaledRow {
            coeffs: raw.iter().map(|c| c / s).collect(),
            rhs: (self.b[r] - self.u_min * sum) / s,
            scale: s,
        }
    }

    /// The tilt-acceleration scale T (rad/s² per unit of t): the larger of
    /// the two tilt rows' scales.
    fn tilt_scale(&self, span: f64) -> f64 {
        self.scaled(1, span)
            .scale
            .max(self.scaled(2, span).scale)
            .max(1e-300)
    }

    /// A point row that no motor moves (all coefficients 0) but that asks
    /// for a non-zero right-hand side can never be held.
    fn rows_consistent(&self, keeps_yaw: bool, span: f64) -> bool {
        Self::point_rows(keeps_yaw).iter().all(|&r| {
            let sr = self.scaled(r, span);
            sr.scale > 0.0 || sr.rhs == 0.0
        })
    }

    /// The rows a point holds: ψ̈ (when yaw is kept), θ̈, φ̈, vertical.
    fn point_rows(keeps_yaw: bool) -> &'static [usize] {
        if keeps_yaw {
            &[0, 1, 2, 3]
        } else {
            &[1, 2, 3]
        }
    }

    /// The tilt margin of `u` (rad/s²; None if the LP fails).
    pub fn margin_at(&self, u: &MotorVector) -> Option<f64> {
        self.solve(Some(u), false, None).map(|(_, t)| t)
    }

    /// Margins at or below this are 0 (rad/s²): 1e-6 of the tilt rows' scale
    /// over the span of the limits, as
    /// `multirotor_control::feedback::FeedbackLaw::unreachable_tilt_directions` judges.
    pub fn tolerance(&self) -> f64 {
        self.span().map_or(0.0, |s| 1e-6 * self.tilt_scale(s))
    }

    /// The static operating point with the largest tilt margin, keeping yaw
    /// (`keeps_yaw`, the type I rows) or giving it up; among the points with
    /// that margin the one farthest from the limits. None when no point
    /// within the limits holds the rows (or the LP fails).
    pub fn best(&self, keeps_yaw: bool) -> Option<TiltMargin> {
        let (_, t) = self.solve(None, keeps_yaw, None)?;
        // keep at least all but 1e-6 of the best margin, move away from the limits
        let (u, _) = self
            .solve(None, keeps_yaw, Some(t * (1.0 - 1e-6)))
            .or_else(|| self.solve(None, keeps_yaw, None))?;
        let margin = self.margin_at(&u).unwrap_or(t);
        Some(TiltMargin {
            u,
            margin,
            keeps_yaw,
        })
    }

    /// The largest tilt acceleration in one direction reachable from `u`
    /// within the limits with thrust, the other tilt row and, with
    /// `hold_yaw`, the yaw row unchanged (one LP per direction, independent
    /// of [`OperatingPoints::margin_at`]'s joint LP).
    pub fn reach(&self, u: &MotorVector, hold_yaw: bool, d: TiltDirection) -> Option<f64> {
        use microlp::{ComparisonOp, OptimizationDirection, Problem};
        let span = self.span()?;
        let (row, sign) = row_and_sign(d);
        let other = 3 - row;
        let solve = || {
            let mut lp = Problem::new(OptimizationDirection::Maximize);
            let target = self.scaled(row, span);
            let w: Vec<_> = self
                .remaining
                .iter()
                .enumerate()
                .map(|(k, &j)| {
                    let v = ((u[j] - self.u_min) / span).clamp(0.0, 1.0);
                    lp.add_var(sign * target.coeffs[k] * target.scale, (-v, 1.0 - v))
                })
                .collect();
            let mut held = vec![other, 3];
            if hold_yaw {
                held.push(0);
            }
            for r in held {
                let sr = self.scaled(r, span);
                if sr.scale > 0.0 {
                    let expr: Vec<_> = w.iter().zip(&sr.coeffs).map(|(&x, &c)| (x, c)).collect();
                    lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, 0.0);
                }
            }
            lp.solve().ok().map(|s| s.objective())
        };
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve))
            .ok()
            .flatten()
    }

    /// Smallest and largest `u_j` (rpm²) of remaining motor `j` over every
    /// static point (None if there is none): a motor with both at `u_min`
    /// sits there at every operating point.
    pub fn input_range(&self, j: usize, keeps_yaw: bool) -> Option<(f64, f64)> {
        use microlp::{ComparisonOp, OptimizationDirection, Problem};
        let span = self.span()?;
        let k = self.remaining.iter().position(|&m| m == j)?;
        if !self.rows_consistent(keeps_yaw, span) {
            return None;
        }
        let extreme = |dir| {
            let solve = || {
                let mut lp = Problem::new(dir);
                let v: Vec<_> = (0..self.remaining.len())
                    .map(|i| lp.add_var(if i == k { 1.0 } else { 0.0 }, (0.0, 1.0)))
                    .collect();
                for &r in Self::point_rows(keeps_yaw) {
                    let sr = self.scaled(r, span);
                    if sr.scale > 0.0 {
                        let expr: Vec<_> =
                            v.iter().zip(&sr.coeffs).map(|(&x, &c)| (x, c)).collect();
                        lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, sr.rhs);
                    }
                }
                lp.solve().ok().map(|s| self.u_min + s.objective() * span)
            };
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve))
                .ok()
                .flatten()
        };
        Some((
            extreme(OptimizationDirection::Minimize)?,
            extreme(OptimizationDirection::Maximize)?,
        ))
    }

    /// The joint LP: maximize t subject to the point rows for u (or u given;
    /// the yaw row with `keeps_yaw`), and for each direction d a δu_d with
    /// `u + δu_d` within the limits, thrust and the other tilt row unchanged
    /// and the target row `= ±t T`. With
    /// `at_least = Some(t0)`: t ≥ t0, maximize the distance of u from the
    /// limits instead. Returns (u, margin in rad/s²).
    fn solve(
        &self,
        fixed: Option<&MotorVector>,
        keeps_yaw: bool,
        at_least: Option<f64>,
    ) -> Option<(MotorVector, f64)> {
        use microlp::{ComparisonOp, OptimizationDirection, Problem};
        let span = self.span()?;
        if fixed.is_none() && !self.rows_consistent(keeps_yaw, span) {
            return None;
        }
        let n = self.remaining.len();
        let tscale = self.tilt_scale(span);
        let solve = || {
            let mut lp = Problem::new(OptimizationDirection::Maximize);
            let t = lp.add_var(
                if at_least.is_some() { 0.0 } else { 1.0 },
                (at_least.map_or(0.0, |t0| (t0 / tscale).min(10.0)), 10.0),
            );
            // v_j = (u_j − u_min)/Δ: variables, or constants when u is given
            enum V {
                Var(microlp::Variable),
                Const(f64),
            }
            let v: Vec<V> = match fixed {
                Some(u) => self
                    .remaining
                    .iter()
                    .map(|&j| V::Const(((u[j] - self.u_min) / span).clamp(0.0, 1.0)))
                    .collect(),
                None => (0..n)
                    .map(|_| V::Var(lp.add_var(0.0, (0.0, 1.0))))
                    .collect(),
            };
            if fixed.is_none() {
                for &r in Self::point_rows(keeps_yaw) {
                    let sr = self.scaled(r, span);
                    if sr.scale == 0.0 {
                        continue;
                    }
                    let expr: Vec<_> = v
                        .iter()
                        .zip(&sr.coeffs)
                        .filter_map(|(x, &c)| match x {
                            V::Var(x) => Some((*x, c)),
                            V::Const(_) => None,
                        })
                        .collect();
                    lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, sr.rhs);
                }
                if at_least.is_some() {
                    // s ≤ v_j ≤ 1 − s, s maximized; then each motor's own
                    // distance s_j (weight 1e-3), so that motors a limit does
                    // not pin move inwards even when another one is pinned
                    let s = lp.add_var(1.0, (0.0, 0.5));
                    for x in &v {
                        if let V::Var(x) = x {
                            let sj = lp.add_var(1e-3 / n as f64, (0.0, 0.5));
                            for d in [s, sj] {
                                lp.add_constraint([(*x, 1.0), (d, -1.0)], ComparisonOp::Ge, 0.0);
                                lp.add_constraint([(*x, 1.0), (d, 1.0)], ComparisonOp::Le, 1.0);
                            }
                        }
                    }
                }
            }
            for d in DIRECTIONS {
                let (row, sign) = row_and_sign(d);
                let w: Vec<_> = v
                    .iter()
                    .map(|x| match x {
                        V::Const(c) => lp.add_var(0.0, (-c, 1.0 - c)),
                        V::Var(_) => lp.add_var(0.0, (-1.0, 1.0)),
                    })
                    .collect();
                for x in v.iter().zip(&w) {
                    if let (V::Var(vj), wj) = x {
                        lp.add_constraint([(*vj, 1.0), (*wj, 1.0)], ComparisonOp::Ge, 0.0);
                        lp.add_constraint([(*vj, 1.0), (*wj, 1.0)], ComparisonOp::Le, 1.0);
                    }
                }
                for r in [3, 3 - row] {
                    let sr = self.scaled(r, span);
                    if sr.scale == 0.0 {
                        continue;
                    }
                    let expr: Vec<_> = w.iter().zip(&sr.coeffs).map(|(&x, &c)| (x, c)).collect();
                    lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, 0.0);
                }
                let target = self.scaled(row, span);
                let mut expr: Vec<_> = w
                    .iter()
                    .zip(&target.coeffs)
                    .map(|(&x, &c)| (x, sign * c * target.scale / tscale))
                    .collect();
                expr.push((t, -1.0));
                lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, 0.0);
            }
            let sol = lp.solve().ok()?;
            let mut u = MotorVector::zeros();
            for (k, &j) in self.remaining.iter().enumerate() {
                u[j] = match &v[k] {
                    V::Var(x) => self.u_min + sol.var_value(*x).clamp(0.0, 1.0) * span,
                    V::Const(_) => fixed.map_or(0.0, |f| f[j]),
                };
            }
            Some((u, *sol.var_value(t) * tscale))
        };
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve))
            .ok()
            .flatten()
    }
}
