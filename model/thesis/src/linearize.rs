//! Linearization around an operating point (6.1)–(6.6) and the
//! controllability test of Theorem 7 (6.7).
//!
//! The state is `δX = (δx, δẋ, δr3, δṙ3)`: the thesis's six rotational states
//! (6.1) followed by altitude and vertical speed (the thrust row of (6.9)), so
//! that altitude can be held too. The thesis's `F_rot`, `G_rot` are the
//! upper-left 6 × 6 and 6 × m blocks.

use nalgebra::{DMatrix, SMatrix, SVector, Vector3};

use crate::allocation::{Allocation, RowSet};
use crate::dynamics::{check_theta, z_matrix, Dynamics, State, StateVector, Wrench};
use crate::error::ModelError;
use crate::frame::{MotorVector, MAX_MOTORS};

/// Number of linearized states: ψ, θ, φ, ψ̇, θ̇, φ̇, r3, ṙ3.
pub const NX: usize = 8;
/// The thesis's rotational states (6.1).
pub const NX_ROT: usize = 6;

pub type MatX = SMatrix<f64, NX, NX>;
pub type MatXU = SMatrix<f64, NX, MAX_MOTORS>;
pub type VecX = SVector<f64, NX>;

/// An operating point (Definition 9, (4.33)–(4.38)): attitude η_op, rates ẋ_op
/// and the feed-forward input u_op.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    /// `x_op = (ψ_op, θ_op, φ_op)`.
    pub x: [f64; 3],
    /// `ẋ_op`.
    pub xdot: [f64; 3],
    /// `u_op` (rpm²), failed motors 0.
    pub u: MotorVector,
}

impl OperatingPoint {
    /// The operating point an allocation defines: the attitude of its flight
    /// state, its u, θ̇ = φ̇ = 0 and ψ̇ = ψ̇* (the steady spin with drag when yaw
    /// is not controlled, else 0). None if the allocation is infeasible.
    /// Z and Y do not depend on ψ, so the linearization at a constant ψ̇* is
    /// time-invariant.
    pub fn from_allocation(a: &Allocation) -> Option<Self> {
        a.u.map(|u| OperatingPoint {
            x: [0.0, a.flight_state.theta, a.flight_state.phi],
            xdot: [a.psi_dot_equilibrium_or_zero(), 0.0, 0.0],
            u,
        })
    }

    /// Is this a spinning operating point (ψ̇* ≠ 0)?
    pub fn is_spinning(&self) -> bool {
        self.xdot[0] != 0.0
    }

    /// The linearized state of a plant state relative to this point. The
    /// angle differences are wrapped into (−π, π] (a roll through 2π, or the
    /// Euler view after a tumble, is the same attitude).
    pub fn delta(&self, s: &StateVector, r3_ref: f64, r3dot_ref: f64) -> VecX {
        VecX::from([
            wrap_angle(s[0] - self.x[0]),
            wrap_angle(s[1] - self.x[1]),
            wrap_angle(s[2] - self.x[2]),
            s[3] - self.xdot[0],
            s[4] - self.xdot[1],
            s[5] - self.xdot[2],
            s[8] - r3_ref,
            s[11] - r3dot_ref,
        ])
    }
}

/// Wrap an angle difference into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    if a > -std::f64::consts::PI && a <= std::f64::consts::PI {
        // already wrapped: what the remainder below gives, without fmod
        return a;
    }
    let two_pi = std::f64::consts::TAU;
    let mut w = a % two_pi;
    if w > std::f64::consts::PI {
        w -= two_pi;
    } else if w <= -std::f64::consts::PI {
        w += two_pi;
    }
    w
}

/// `F`, `G` at an operating point, (6.2)–(6.6), extended with altitude.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// `F = [[0, I], [f_x, f_ẋ]]` (plus the altitude rows).
    pub f: MatX,
    /// `G = [[0], [Z(η_op) S_rot'], [0], [e3ᵀ B S_tra'/m]]`; failed motors' columns zero.
    pub g: MatXU,
    /// Remaining motors, 0-based.
    pub remaining: Vec<usize>,
    pub op: OperatingPoint,
    /// The motor limits `[u_min, u_max]` (rpm²) of the frame.
    pub u_limits: (f64, f64),
}

impl Linearization {
    /// The remaining motors whose operating input is inside the limits with a
    /// margin of at least 1e-3 of the span both ways: the ones a feedback can
    /// move up and down.
    pub fn two_sided_motors(&self) -> Vec<usize> {
        let (lo, hi) = self.u_limits;
        let tol = 1e-3 * (hi - lo).abs().min(1e12);
        self.remaining
            .iter()
            .copied()
            .filter(|&j| self.op.u[j] - lo > tol && hi - self.op.u[j] > tol)
            .collect()
    }
    /// The thesis's `F_rot` (6 × 6).
    pub fn f_rot(&self) -> SMatrix<f64, NX_ROT, NX_ROT> {
        self.f.fixed_view::<NX_ROT, NX_ROT>(0, 0).into_owned()
    }
    /// The thesis's `G_rot` (6 × (2p − n)), remaining motors only.
    pub fn g_rot(&self) -> DMatrix<f64> {
        DMatrix::from_fn(NX_ROT, self.remaining.len(), |i, j| {
            self.g[(i, self.remaining[j])]
        })
    }
    /// `f_x` (3 × 3), (6.4).
    pub fn f_x(&self) -> SMatrix<f64, 3, 3> {
        self.f.fixed_view::<3, 3>(3, 0).into_owned()
    }
    /// `f_ẋ` (3 × 3), (6.5).
    pub fn f_xdot(&self) -> SMatrix<f64, 3, 3> {
        self.f.fixed_view::<3, 3>(3, 3).into_owned()
    }
}

/// Linearize the nonlinear plant at `op` by central differences of the
/// right-hand side (Jacobians (6.4)–(6.5)); `G` is exact, (6.6).
pub fn linearize(dynamics: &Dynamics, op: &OperatingPoint) -> Result<Linearization, ModelError> {
    check_theta(op.x[1])?;
    for v in op.x.iter().chain(op.xdot.iter()).chain(op.u.iter()) {
        crate::error::finite("operating point", *v)?;
    }
    let base = State {
        x: op.x,
        xdot: op.xdot,
        r: [0.0, 0.0, 0.0],
        rdot: [0.0; 3],
    }
    .to_vector();
    let u = dynamics.motor_inputs(&op.u);
    let w = Wrench::default();
    // state index in the 12-vector for each linearized state
    const IDX: [usize; NX] = [0, 1, 2, 3, 4, 5, 8, 11];
    let mut f = MatX::zeros();
    for (col, &k) in IDX.iter().enumerate() {
        let h = 1e-6 * (1.0 + base[k].abs());
        let mut sp = base;
        let mut sm = base;
        sp[k] += h;
        sm[k] -= h;
        let d = (dynamics.rhs(&sp, &u, &w) - dynamics.rhs(&sm, &u, &w)) / (2.0 * h);
        for (row, &kr) in IDX.iter().enumerate() {
            f[(row, col)] = d[kr];
        }
    }
    // the kinematic rows are exact: d/dt x = ẋ, d/dt r3 = ṙ3
    for i in 0..3 {
        for j in 0..NX {
            f[(i, j)] = if j == i + 3 { 1.0 } else { 0.0 };
        }
    }
    for j in 0..NX {
        f[(6, j)] = if j == 7 { 1.0 } else { 0.0 };
    }
    let z = z_matrix(&dynamics.frame().inertia(), op.x[1], op.x[2])
        .ok_or(ModelError::SingularAttitude { theta: op.x[1] })?;
    let wmat = z * dynamics.s_rot();
    let vertical = op.x[1].cos() * op.x[2].cos() / dynamics.frame().params().mass;
    let mut g = MatXU::zeros();
    for j in 0..MAX_MOTORS {
        for i in 0..3 {
            g[(3 + i, j)] = wmat[(i, j)];
        }
        g[(7, j)] = vertical * dynamics.thrust_row()[j];
    }
    Ok(Linearization {
        f,
        g,
        remaining: dynamics.fault_set().remaining_motors(),
        op: *op,
        u_limits: (
            dynamics.frame().params().u_min,
            dynamics.frame().params().u_max,
        ),
    })
}

/// Rank of the controllability matrix `[G, FG, …, F^{n−1}G]` (6.7) over the
/// chosen states, with every column scaled to unit norm before the SVD
/// (entries are ~1e−7 per rpm²).
pub fn controllability_rank(lin: &Linearization, states: &[usize]) -> usize {
    controllability_rank_with(lin, states, &lin.remaining)
}

/// [`controllability_rank`] with only the motors `inputs` (0-based) moving.
pub fn controllability_rank_with(lin: &Linearization, states: &[usize], inputs: &[usize]) -> usize {
    let n = states.len();
    let m = inputs.len();
    if n == 0 || m == 0 {
        return 0;
    }
    let f = DMatrix::from_fn(n, n, |i, j| lin.f[(states[i], states[j])]);
    let g = DMatrix::from_fn(n, m, |i, j| lin.g[(states[i], inputs[j])]);
    let mut blocks = Vec::with_capacity(n);
    let mut cur = g;
    for _ in 0..n {
        blocks.push(cur.clone());
        cur = &f * &cur;
    }
    let mut c = DMatrix::zeros(n, n * m);
    for (b, blk) in blocks.iter().enumerate() {
        c.view_mut((0, b * m), (n, m)).copy_from(blk);
    }
    for mut col in c.column_iter_mut() {
        let s = col.norm();
        if s > 0.0 {
            col /= s;
        }
    }
    let Some(svd) = nalgebra::linalg::SVD::try_new(c, false, false, 1e-15, 100_000) else {
        return 0;
    };
    let sv = svd.singular_values;
    let max = sv.max();
    sv.iter().filter(|&&s| s > 1e-9 * max.max(1e-300)).count()
}

/// The states a fault type can control: all eight in type I; without ψ, ψ̇
/// in type II; without ψ, ψ̇ and the lost tilt axis in case (D).
pub fn controlled_states(rows: RowSet, altitude: bool) -> Vec<usize> {
    let mut s: Vec<usize> = match rows {
        RowSet::All => vec![0, 1, 2, 3, 4, 5],
        RowSet::NoYaw => vec![1, 2, 4, 5],
        RowSet::Line { tilt_row } => vec![tilt_row, tilt_row + 3],
    };
    if altitude {
        s.extend([6, 7]);
    }
    s
}

/// Body-axis torque of inputs u, for diagnostics.
pub fn torque(dynamics: &Dynamics, u: &MotorVector) -> Vector3<f64> {
    dynamics.s_rot() * u
}
