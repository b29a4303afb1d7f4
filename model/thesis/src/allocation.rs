//! Allocation: the remaining-motor input vector for a commanded flight state
//! and a fault set (Theorems 4, 5, 6; (4.42)–(4.50), Q of (5.1)–(5.2)).
//!
//! The square system `A u = b` stacks the physical rows — `Z(η) S_rot`
//! (ψ̈, θ̈, φ̈) and `e3ᵀ B(x) S_tra / m` (vertical), `b = (ψ̈, θ̈, φ̈, c + g)` —
//! and, where motors outnumber them, rows of Q with `b' = 0`.
//! Type I (Theorem 5) keeps all four physical rows; type II (Theorem 6) drops
//! the ψ̈ row and yaw follows from (4.40); when the remaining motors lie on one
//! line through the centre (quad {1,3}, case (D)) the identically zero tilt row
//! goes too. When the thesis's rule gives a singular system or an input outside
//! `[u_min, u_max]`, but a realizable input exists in the null space of the
//! physical rows, the one with the largest margin from both limits is returned
//! and the result says so.
//!
//! Beyond the thesis, in the physical model (drag on): when the point found
//! leaves a tilt direction out of reach (tilt margin 0, [`crate::tilt_margin`]),
//! or none is found with yaw kept, the other static operating points of the
//! remaining motors are searched, keeping yaw first and then giving it up
//! (a spin about body E3 at ψ̇*), and the one with the largest tilt margin is
//! flown if it has a margin ([`Method::TiltMargin`]; docs/physics.md).

use nalgebra::{DMatrix, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::dynamics::{check_theta, z_matrix};
use crate::error::{finite, ModelError};
use crate::fault::FaultSet;
use crate::frame::{Frame, FrameKind, Mat3xN, MotorVector, MAX_MOTORS};
use crate::tilt_margin::{OperatingPoints, TiltMargin};

type Mat8 = SMatrix<f64, MAX_MOTORS, MAX_MOTORS>;

/// The commanded flight state of Table 4.1.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlightState {
    /// Pitch to hold (rad).
    pub theta: f64,
    /// Roll to hold (rad).
    pub phi: f64,
    /// Yaw acceleration (rad/s²); not controlled in type II.
    pub psi_ddot: f64,
    /// Pitch acceleration (rad/s²).
    pub theta_ddot: f64,
    /// Roll acceleration (rad/s²).
    pub phi_ddot: f64,
    /// Vertical acceleration (m/s²); 0 = constant altitude, (4.6).
    pub c: f64,
}

impl FlightState {
    /// Hover: level, no acceleration ((ii) of Table 4.1).
    pub fn hover() -> Self {
        Self::default()
    }
    /// Reject NaN/∞ and θ at ±π/2.
    pub fn validate(&self) -> Result<(), ModelError> {
        finite("theta", self.theta)?;
        finite("phi", self.phi)?;
        finite("psi_ddot", self.psi_ddot)?;
        finite("theta_ddot", self.theta_ddot)?;
        finite("phi_ddot", self.phi_ddot)?;
        finite("c", self.c)?;
        check_theta(self.theta)
    }
}

/// Severity of a fault set (Table 4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum FaultType {
    /// (I) No problem: every flight state of Table 4.1 (Theorem 5).
    TypeI,
    /// (II) Admissible problem: yaw is not controlled (Theorem 6).
    TypeII,
    /// No realizable flight state.
    Infeasible,
}

impl FaultType {
    /// `"I"`, `"II"` or `"infeasible"` as on the command line.
    pub fn label(self) -> &'static str {
        match self {
            FaultType::TypeI => "I",
            FaultType::TypeII => "II",
            FaultType::Infeasible => "infeasible",
        }
    }
}

/// Which physical rows the system keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum RowSet {
    /// ψ̈, θ̈, φ̈ and thrust: type I.
    All,
    /// θ̈, φ̈ and thrust: type II.
    NoYaw,
    /// One tilt row and thrust, the motors on one line (case (D)); the kept
    /// tilt row is 1 (θ̈) or 2 (φ̈).
    Line { tilt_row: usize },
}

impl RowSet {
    /// Indices into (ψ̈, θ̈, φ̈, thrust).
    pub fn rows(self) -> &'static [usize] {
        match self {
            RowSet::All => &[0, 1, 2, 3],
            RowSet::NoYaw => &[1, 2, 3],
            RowSet::Line { tilt_row: 1 } => &[1, 3],
            RowSet::Line { .. } => &[2, 3],
        }
    }
}

/// How the input was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// `A u = b` squared with Q and `b' = 0`, as the thesis does.
    ThesisQ,
    /// The realizable input with the largest margin from `u_min` and `u_max`
    /// in the null space of the physical rows.
    LargestMargin,
    /// The static operating point with the largest tilt margin
    /// ([`crate::tilt_margin`]), flown because the thesis's point leaves a
    /// tilt direction out of reach or does not exist with yaw kept; with
    /// `rows = NoYaw` it gives yaw up and spins at ψ̇* (beyond the thesis).
    TiltMargin,
    /// A described vehicle ([`FrameKind::Custom`]) whose remaining motors
    /// outnumber the physical rows: the thesis's Q rule is for its symmetric
    /// frames only, so the realizable input with the largest margin from
    /// `u_min` and `u_max` among those meeting the physical rows (the same
    /// linear program as [`Method::LargestMargin`]) is the operating point.
    /// (With as many motors as rows the solution is unique and
    /// [`Method::ThesisQ`] is reported, no Q row being needed.)
    General,
}

impl Method {
    /// `thesis_q`, `largest_margin`, `tilt_margin` or `general`, as in the JSON of the CLIs.
    pub fn label(self) -> &'static str {
        match self {
            Method::ThesisQ => "thesis_q",
            Method::LargestMargin => "largest_margin",
            Method::TiltMargin => "tilt_margin",
            Method::General => "general",
        }
    }
}

/// The result of an allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    pub frame: FrameKind,
    /// The vehicle's name on the wire ([`Frame::wire_name`]): `quad`, `hexa`,
    /// `octo` for the thesis's frames, a described vehicle's own name.
    pub vehicle: String,
    pub fault_set: FaultSet,
    pub flight_state: FlightState,
    pub fault_type: FaultType,
    /// The physical rows kept (None when infeasible before classification).
    pub rows: Option<RowSet>,
    /// Feed-forward inputs u (rpm²), failed motors 0; None when infeasible.
    pub u: Option<MotorVector>,
    /// Resulting yaw acceleration (rad/s²): the command in type I, (4.40) otherwise
    /// (at ψ̇ = 0, e.g. −12.3371 for the quad with motor 2 failed).
    pub psi_ddot: f64,
    /// The steady yaw rate ψ̇* (rad/s) at which the frame's drag balances the
    /// yaw torque of u when yaw is not controlled (type II and case (D)),
    /// beyond the thesis ([`crate::aero`]); `Some(0.0)` when yaw is held or
    /// ψ̈ = 0; `Some(0.0)` too without drag (the thesis's spin never settles:
    /// then see [`Allocation::spin_settles`]); None when the drag cannot balance it.
    pub psi_dot_equilibrium: Option<f64>,
    pub method: Option<Method>,
    /// Smallest distance of a remaining motor's input from `u_min` or `u_max` (rpm²).
    pub margin: f64,
    /// The tilt margin of u (rad/s²): the smallest of the largest tilt
    /// accelerations ±θ̈, ±φ̈ reachable within the limits with thrust and the
    /// other tilt row held ([`crate::tilt_margin`]); 0 when a direction is
    /// out of reach or there is no u.
    pub tilt_margin: f64,
    /// Why infeasible, or what was done instead of the thesis's rule.
    pub message: String,
    /// The partial faults this allocation assumed known ([`crate::partial::allocate`]); empty from [`Allocator::solve`].
    pub partial: crate::partial::PartialFaults,
    /// The system that was solved, kept for the condition number (computed on demand).
    system: Option<SolvedSystem>,
}

impl Allocation {
    /// Motor speeds ω = √u (rpm), failed 0. Inputs below zero (possible only
    /// when `u_min < 0` disables the limit) are reported as −√|u|.
    pub fn rpm(&self) -> Vec<f64> {
        let n = self.frame.motors();
        match &self.u {
            Some(u) => (0..n).map(|j| signed_sqrt(u[j])).collect(),
            None => vec![0.0; n],
        }
    }
    /// The inputs as a plain vector of length 2p (zeros when infeasible).
    pub fn u_vec(&self) -> Vec<f64> {
        let n = self.frame.motors();
        match &self.u {
            Some(u) => (0..n).map(|j| u[j]).collect(),
            None => vec![0.0; n],
        }
    }
    pub fn is_feasible(&self) -> bool {
        self.u.is_some()
    }
    /// Does the vehicle settle at a steady yaw rate (ψ̈ = 0, or drag balancing it)?
    pub fn spin_settles(&self) -> bool {
        self.psi_ddot == 0.0
            || self.fault_type == FaultType::TypeI
            || matches!(self.psi_dot_equilibrium, Some(r) if r != 0.0)
    }
    /// ψ̇* as sent on the wire: 0 when yaw is held, without drag, or when none exists.
    pub fn psi_dot_equilibrium_or_zero(&self) -> f64 {
        self.psi_dot_equilibrium.unwrap_or(0.0)
    }
    /// The one-line degenerate case (D).
    pub fn is_line_case(&self) -> bool {
        matches!(self.rows, Some(RowSet::Line { .. }))
    }
    /// 2-norm condition number of the row-equilibrated system solved
    /// (∞ when there is none).
    pub fn condition_number(&self) -> f64 {
        // the motors the system was solved for: a stuck one is not among them
        let remaining: Vec<usize> = self
            .fault_set
            .remaining_motors()
            .into_iter()
            .filter(|&j| self.partial.stuck_u(j).is_none())
            .collect();
        let matrix = match &self.system {
            Some(SolvedSystem::Square { a, rows }) => {
                Some(DMatrix::from_fn(*rows, *rows, |i, j| a[(i, j)]))
            }
            Some(SolvedSystem::Physical { p, rows }) => {
                Some(rows_submatrix(p, rows.rows(), &remaining))
            }
            None => None,
        };
        match &matrix {
            Some(a) => {
                let Some(svd) =
                    nalgebra::linalg::SVD::try_new(a.clone(), false, false, 1e-15, 100_000)
                else {
                    return f64::INFINITY;
                };
                let sv = svd.singular_values;
                let max = sv.max();
                let min = sv.iter().cloned().fold(f64::INFINITY, f64::min);
                if min > 0.0 {
                    max / min
                } else {
                    f64::INFINITY
                }
            }
            None => f64::INFINITY,
        }
    }
}

/// What was solved, without allocating on the hot path.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // kept inline: no heap allocation on the hot path
enum SolvedSystem {
    /// The row-equilibrated square system of the Q rule; its first `rows` rows act on the remaining motors.
    Square { a: Mat8, rows: usize },
    /// The kept physical rows (largest-margin solution).
    Physical {
        p: SMatrix<f64, 4, MAX_MOTORS>,
        rows: RowSet,
    },
}

/// ω = √u keeping the sign of u, so a negative input never becomes NaN.
pub fn signed_sqrt(u: f64) -> f64 {
    if u >= 0.0 {
        u.sqrt()
    } else {
        -(-u).sqrt()
    }
}

/// The constant matrix Q of (5.1) (hexa) and (5.2) (octo); none for the quad.
/// None for a described vehicle ([`FrameKind::Custom`]): the thesis gives Q
/// only for its symmetric frames, and the general method decides
/// ([`Method::General`]).
pub fn q_matrix(kind: FrameKind) -> &'static [[f64; MAX_MOTORS]] {
    const fn row(entries: [f64; 8]) -> [f64; MAX_MOTORS] {
        let mut r = [0.0; MAX_MOTORS];
        let mut j = 0;
        while j < 8 {
            r[j] = entries[j];
            j += 1;
        }
        r
    }
    const HEXA: [[f64; MAX_MOTORS]; 2] = [
        row([0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        row([0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0]),
    ];
    const OCTO: [[f64; MAX_MOTORS]; 4] = [
        row([0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        row([0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
        row([0.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0, 0.0]),
        row([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 1.0]),
    ];
    match kind {
        FrameKind::Quad | FrameKind::Custom(_) => &[],
        FrameKind::Hexa => &HEXA,
        FrameKind::Octo => &OCTO,
    }
}

/// The Q rows ((5.1), (5.2)) that square the system (the rule in docs/model.md,
/// which reproduces every printed case): delete the failed
/// columns, keep in index order the first rows whose non-zero entries avoid
/// every failed motor, as many as needed; if too few are clean, append the
/// others in index order with their failed entries deleted. None if Q has too few rows.
pub fn q_rows(fault_set: &FaultSet, needed: usize) -> Option<QRows> {
    let q = q_matrix(fault_set.kind());
    if needed > q.len() {
        return None;
    }
    let touches_failed =
        |row: &[f64; MAX_MOTORS]| (0..MAX_MOTORS).any(|j| row[j] != 0.0 && fault_set.is_failed(j));
    let delete = |row: &[f64; MAX_MOTORS]| {
        let mut r = *row;
        for (j, v) in r.iter_mut().enumerate() {
            if fault_set.is_failed(j) {
                *v = 0.0;
            }
        }
        r
    };
    let clean = q.iter().filter(|r| !touches_failed(r));
    let dirty = q.iter().filter(|r| touches_failed(r));
    let mut out = QRows {
        rows: [[0.0; MAX_MOTORS]; 4],
        len: 0,
    };
    for r in clean.chain(dirty).take(needed) {
        out.rows[out.len] = delete(r);
        out.len += 1;
    }
    Some(out)
}

/// Up to four Q rows, in order, without allocating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QRows {
    rows: [[f64; MAX_MOTORS]; 4],
    len: usize,
}

impl QRows {
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    pub fn iter(&self) -> impl Iterator<Item = &[f64; MAX_MOTORS]> {
        self.rows[..self.len].iter()
    }
}

/// Allocation for one frame and fault set. Cheap to build; [`Allocator::solve`]
/// is the per-flight-state work.
#[derive(Debug, Clone)]
pub struct Allocator {
    frame: Frame,
    fault_set: FaultSet,
    s_rot: Mat3xN,
    remaining: Vec<usize>,
    /// Body torque rows of the remaining motors that are identically zero.
    zero_body_row: [bool; 2],
    /// The dynamics with drag, for ψ̇* (None without drag).
    spin: Option<crate::dynamics::Dynamics>,
    /// Search the other static operating points for tilt margin
    /// ([`Allocator::with_tilt_margin_search`]); on with drag.
    tilt_margin_search: bool,
}

/// Relative tolerance of the rank tests.
const RANK_TOL: f64 = 1e-8;

impl Allocator {
    pub fn new(frame: Frame, fault_set: FaultSet) -> Result<Self, ModelError> {
        fault_set.check_frame(frame.kind())?;
        let s_rot = fault_set.delete_columns(frame.s_rot());
        let scale = frame.params().arm * frame.params().k_f;
        let zero_body_row = [
            s_rot.row(0).amax() < 1e-12 * scale,
            s_rot.row(1).amax() < 1e-12 * scale,
        ];
        let spin = match frame.params().drag {
            Some(_) => Some(crate::dynamics::Dynamics::new(frame.clone(), fault_set)?),
            None => None,
        };
        Ok(Allocator {
            tilt_margin_search: spin.is_some(),
            spin,
            remaining: fault_set.remaining_motors(),
            frame,
            fault_set,
            s_rot,
            zero_body_row,
        })
    }

    pub fn frame(&self) -> &Frame {
        &self.frame
    }
    pub fn fault_set(&self) -> &FaultSet {
        &self.fault_set
    }

    /// Search the other static operating points when the thesis's leaves a
    /// tilt direction out of reach (or none exists with yaw kept), and fly
    /// the one with the largest tilt margin ([`Method::TiltMargin`]). On by
    /// default in the physical model (the frame has drag: a spin given up for
    /// it settles at ψ̇*), off in the thesis's (its operating points stay).
    pub fn with_tilt_margin_search(mut self, on: bool) -> Self {
        self.tilt_margin_search = on;
        self
    }

    /// The static operating points of a flight state ([`crate::tilt_margin`]).
    pub fn operating_points<'a>(
        &'a self,
        phys: &'a SMatrix<f64, 4, MAX_MOTORS>,
        b: [f64; 4],
    ) -> OperatingPoints<'a> {
        let p = self.frame.params();
        OperatingPoints {
            rows: phys,
            b,
            remaining: &self.remaining,
            u_min: p.u_min,
            u_max: p.u_max,
        }
    }

    /// The physical rows at attitude (θ, φ): `Z(η) S_rot` (ψ̈, θ̈, φ̈) and
    /// `e3ᵀ B S_tra / m`, with the right-hand side `(ψ̈, θ̈, φ̈, c + g)`.
    /// Failed columns are zero.
    pub fn physical_rows(
        &self,
        fs: &FlightState,
    ) -> Result<(SMatrix<f64, 4, MAX_MOTORS>, [f64; 4]), ModelError> {
        let p = self.frame.params();
        let z = z_matrix(&self.frame.inertia(), fs.theta, fs.phi)
            .ok_or(ModelError::SingularAttitude { theta: fs.theta })?;
        let w = z * self.s_rot;
        let vertical = fs.theta.cos() * fs.phi.cos() / p.mass;
        let mut rows = SMatrix::<f64, 4, MAX_MOTORS>::zeros();
        for j in 0..MAX_MOTORS {
            rows[(0, j)] = w[(0, j)];
            rows[(1, j)] = w[(1, j)];
            rows[(2, j)] = w[(2, j)];
            if j < self.frame.motors() && !self.fault_set.is_failed(j) {
                // the E3 component of the rotor's thrust: k_F for the thesis's
                // frames (the E3 row of (3.41)); a tilted rotor's lateral
                // thrust is not in the controller's model (docs/vehicle.md)
                rows[(3, j)] = vertical * self.frame.s_tra()[(2, j)];
            }
        }
        Ok((rows, [fs.psi_ddot, fs.theta_ddot, fs.phi_ddot, fs.c + p.g]))
    }

    /// Classify by rank (Table 4.2): four physical rows of rank 4 → type I;
    /// else θ̈, φ̈, thrust of rank 3 → type II; remaining motors on one line
    /// through the centre → one tilt row and thrust (case (D), yaw free);
    /// else none.
    pub fn classify(&self, rows: &SMatrix<f64, 4, MAX_MOTORS>) -> Option<RowSet> {
        if rank_of_rows(rows, &[0, 1, 2, 3]) == 4 {
            return Some(RowSet::All);
        }
        if rank_of_rows(rows, &[1, 2, 3]) == 3 {
            return Some(RowSet::NoYaw);
        }
        if self.zero_body_row[0] != self.zero_body_row[1] {
            // body E1 torque gone → roll lost; keep the pitch row, and vice versa
            let tilt_row = if self.zero_body_row[0] { 1 } else { 2 };
            if rank_of_rows(rows, &[tilt_row, 3]) == 2 {
                return Some(RowSet::Line { tilt_row });
            }
        }
        None
    }

    /// Solve for a flight state. Errors only for invalid input (NaN, θ at ±π/2);
    /// an infeasible fault set is a result with `fault_type == Infeasible` and a reason.
    pub fn solve(&self, fs: &FlightState) -> Result<Allocation, ModelError> {
        fs.validate()?;
        let p = self.frame.params();
        let mut out = Allocation {
            frame: self.frame.kind(),
            vehicle: self.frame.wire_name(),
            fault_set: self.fault_set,
            flight_state: *fs,
            fault_type: FaultType::Infeasible,
            rows: None,
            u: None,
            psi_ddot: 0.0,
            psi_dot_equilibrium: Some(0.0),
            method: None,
            margin: 0.0,
            tilt_margin: 0.0,
            message: String::new(),
            partial: crate::partial::PartialFaults::none(),
            system: None,
        };
        if self.remaining.is_empty() {
            out.psi_dot_equilibrium = None;
            out.message = format!(
                "every motor of the {} has failed {}: nothing produces thrust",
                self.frame.name(),
                self.fault_set.label()
            );
            return Ok(out);
        }
        if fs.theta.cos() * fs.phi.cos() <= 1e-9 {
            out.message = format!(
                "attitude θ = {}, φ = {} points the thrust sideways or down: no vertical force can hold c = {}",
                fs.theta, fs.phi, fs.c
            );
            return Ok(out);
        }
        let (phys, b) = self.physical_rows(fs)?;
        let Some(rowset) = self.classify(&phys) else {
            out.message = format!(
                "remaining motors {} cannot hold roll and pitch with thrust: rank of the θ̈, φ̈, thrust rows < 3 and they are not on one line through the centre",
                motor_list(&self.remaining)
            );
            return Ok(out);
        };
        let mut rowset = rowset;
        out.rows = Some(rowset);
        out.fault_type = match rowset {
            RowSet::All => FaultType::TypeI,
            _ => FaultType::TypeII,
        };
        let keep = rowset.rows();
        let k = self.remaining.len();
        let mut thesis_problem = String::new();
        // a described vehicle has no Q, nor has a frame with a known partial
        // fault (asymmetric): the general method when the system is not square
        let general =
            (!self.frame.kind().is_thesis() || self.frame.is_degraded()) && k > keep.len();
        // --- the thesis's rule: square with Q, b' = 0
        if general {
            thesis_problem = if self.frame.kind().is_thesis() {
                "a motor's known loss of effectiveness makes the frame asymmetric: the Q rule (5.1)-(5.2) is the thesis's choice for its symmetric frames".into()
            } else {
                "the vehicle is not one of the thesis's frames, whose Q rule (5.1)-(5.2) is the thesis's choice among the inputs".into()
            };
        } else if let Some(q) = q_rows(&self.fault_set, k.saturating_sub(keep.len())) {
            // the square system over the remaining motors only (k × k)
            let rem = &self.remaining;
            let mut a = Mat8::zeros();
            let mut rhs = MotorVector::zeros();
            let mut r = 0;
            for &i in keep {
                for (c, &j) in rem.iter().enumerate() {
                    a[(r, c)] = phys[(i, j)];
                }
                rhs[r] = b[i];
                r += 1;
            }
            for qr in q.iter() {
                for (c, &j) in rem.iter().enumerate() {
                    a[(r, c)] = qr[j];
                }
                rhs[r] = 0.0;
                r += 1;
            }
            debug_assert_eq!(r, k);
            equilibrate(&mut a, &mut rhs);
            match solve_square(&a, &rhs, k) {
                Some(x) => {
                    let mut u = MotorVector::zeros();
                    for (c, &j) in rem.iter().enumerate() {
                        u[j] = x[c];
                    }
                    out.system = Some(SolvedSystem::Square { a, rows: k });
                    match self.within_limits(&mut u) {
                        Ok(()) => {
                            out.u = Some(u);
                            out.method = Some(Method::ThesisQ);
                        }
                        Err(why) => thesis_problem = why,
                    }
                }
                None => {
                    thesis_problem = "the Q rule gives a singular system".into();
                }
            }
        } else {
            thesis_problem = format!(
                "Q has too few rows to square {} motors against {} physical rows",
                k,
                keep.len()
            );
        }
        // --- otherwise: the realizable input with the largest margin
        let mut infeasible = None;
        if out.u.is_none() {
            match largest_margin(&phys, &b, keep, &self.remaining, p.u_min, p.u_max) {
                Ok(u) => {
                    out.u = Some(u);
                    out.system = Some(SolvedSystem::Physical {
                        p: phys,
                        rows: rowset,
                    });
                    if general {
                        out.method = Some(Method::General);
                        out.message = format!(
                            "{thesis_problem}; the general method: the realizable input with the largest margin from u_min and u_max"
                        );
                    } else {
                        out.method = Some(Method::LargestMargin);
                        out.message = format!(
                            "{thesis_problem}; used the realizable input with the largest margin from u_min and u_max instead"
                        );
                    }
                }
                Err(why) => infeasible = Some(format!("{thesis_problem}; {why}")),
            }
        }
        // --- beyond the thesis: the static operating point with the largest tilt margin
        let ops = self.operating_points(&phys, b);
        let eps = ops.tolerance();
        let tilt_margin = |u: &MotorVector| ops.margin_at(u).filter(|&m| m > eps).unwrap_or(0.0);
        out.tilt_margin = out.u.as_ref().map_or(0.0, tilt_margin);
        if self.tilt_margin_search && out.tilt_margin == 0.0 {
            if let Some(m) = self.tilt_margin_point(&ops, rowset, out.u.is_none()) {
                let why = match &infeasible {
                    Some(why) => format!("type I: {why}"),
                    None => "the operating point found leaves a tilt direction out of reach within [u_min, u_max]".into(),
                };
                let yaw = if m.keeps_yaw {
                    "keeping yaw"
                } else {
                    "giving up yaw (a spin about body E3 at ψ̇*)"
                };
                let margin = if m.margin > eps {
                    format!("{:.4} rad/s²", m.margin)
                } else {
                    "0 (no static point reaches every tilt direction; only the spin takes a tilt back)".into()
                };
                out.message = format!(
                    "{why}; flying the static operating point with the largest tilt margin, {margin}, {yaw}"
                );
                if !m.keeps_yaw {
                    rowset = RowSet::NoYaw;
                    out.rows = Some(rowset);
                    out.fault_type = FaultType::TypeII;
                }
                out.u = Some(m.u);
                out.method = Some(Method::TiltMargin);
                out.system = Some(SolvedSystem::Physical {
                    p: phys,
                    rows: rowset,
                });
                out.tilt_margin = if m.margin > eps { m.margin } else { 0.0 };
                infeasible = None;
            }
        }
        if let Some(why) = infeasible {
            out.fault_type = FaultType::Infeasible;
            out.message = why;
            return Ok(out);
        }
        if let Some(u) = &out.u {
            out.psi_ddot = phys.row(0).transpose().dot(u);
            // ψ̈ that is rounding (the survivors' yaw torques cancel) is no spin
            let yaw_scale = phys.row(0).amax() * p.u_max.abs().min(1e12);
            if out.psi_ddot.abs() <= 1e-12 * yaw_scale {
                out.psi_ddot = 0.0;
            }
            if rowset != RowSet::All && out.psi_ddot != 0.0 {
                if let Some(d) = &self.spin {
                    out.psi_dot_equilibrium = d.steady_yaw_rate(fs.theta, fs.phi, u);
                    if let (Some(Method::TiltMargin), Some(r)) =
                        (out.method, out.psi_dot_equilibrium)
                    {
                        out.message = format!("{} = {r:.4} rad/s", out.message);
                    }
                    if out.psi_dot_equilibrium.is_none() {
                        let m = "yaw is not controlled and the drag cannot balance the yaw torque: the spin does not settle";
                        out.message = if out.message.is_empty() {
                            m.to_string()
                        } else {
                            format!("{}; {m}", out.message)
                        };
                    }
                }
            }
            out.margin = self
                .remaining
                .iter()
                .map(|&j| (u[j] - p.u_min).min(p.u_max - u[j]))
                .fold(f64::INFINITY, f64::min);
            if let RowSet::Line { tilt_row } = rowset {
                let lost = if tilt_row == 1 { "roll" } else { "pitch" };
                let m = format!(
                    "case (D): remaining motors {} lie on one line through the centre; {lost} and yaw are not controlled",
                    motor_list(&self.remaining)
                );
                out.message = if out.message.is_empty() {
                    m
                } else {
                    format!("{m}; {}", out.message)
                };
            }
        }
        Ok(out)
    }

    /// The static operating point with the largest tilt margin
    /// ([`crate::tilt_margin`]): keeping yaw first (type I rows), then giving
    /// it up; one with a margin, or with `any` (no point with the thesis's
    /// rows) the best even at margin 0. None in case (D), where a tilt row is
    /// identically zero and no point has a margin.
    fn tilt_margin_point(
        &self,
        ops: &OperatingPoints,
        rowset: RowSet,
        any: bool,
    ) -> Option<TiltMargin> {
        if matches!(rowset, RowSet::Line { .. }) {
            return None;
        }
        let eps = ops.tolerance();
        if rowset == RowSet::All {
            if let Some(m) = ops.best(true).filter(|m| m.margin > eps) {
                return Some(m);
            }
        }
        ops.best(false).filter(|m| m.margin > eps || any)
    }

    /// Accept u if every remaining input is within the limits (tiny rounding
    /// beyond a limit is snapped onto it); say which input is not otherwise.
    fn within_limits(&self, u: &mut MotorVector) -> Result<(), String> {
        let p = self.frame.params();
        let scale = self
            .remaining
            .iter()
            .map(|&j| u[j].abs())
            .fold(p.u_max.abs().min(1e9), f64::max);
        let tol = 1e-10 * scale;
        // a described vehicle squares no system with Q: its square system is the unique solution
        let thesis = self.frame.kind().is_thesis();
        let rule = if thesis {
            "the Q rule"
        } else {
            "the unique solution (as many remaining motors as rows)"
        };
        for &j in &self.remaining {
            if !u[j].is_finite() {
                return Err(format!("{rule} gives a non-finite u_{}", j + 1));
            }
            if u[j] < p.u_min - tol {
                return Err(format!(
                    "{rule} gives u_{} = {:.6e} rpm² < u_min = {:.6e}",
                    j + 1,
                    u[j],
                    p.u_min
                ));
            }
            if u[j] > p.u_max + tol {
                let why = if thesis {
                    String::new()
                } else {
                    // what a designer asks: how far short the motors fall
                    let vertical: f64 = self.frame.s_tra().row(2).sum();
                    format!(
                        " (motor {} would need {:.0} % of its largest thrust; the vehicle's thrust-to-weight ratio is {:.2} with every motor)",
                        j + 1,
                        100.0 * u[j] / p.u_max,
                        vertical * p.u_max / (p.mass * p.g)
                    )
                };
                return Err(format!(
                    "{rule} gives u_{} = {:.6e} rpm² > u_max = {:.6e}{why}",
                    j + 1,
                    u[j],
                    p.u_max
                ));
            }
        }
        for &j in &self.remaining {
            u[j] = u[j].clamp(p.u_min, p.u_max);
        }
        Ok(())
    }
}

/// Gaussian elimination with partial pivoting on the leading k × k block;
/// None when a pivot falls below 1e-11 of the largest (singular system).
fn solve_square(a: &Mat8, b: &MotorVector, k: usize) -> Option<MotorVector> {
    let mut m = *a;
    let mut x = *b;
    let mut max_pivot: f64 = 0.0;
    for col in 0..k {
        let (mut p, mut best) = (col, m[(col, col)].abs());
        for r in col + 1..k {
            let v = m[(r, col)].abs();
            if v > best {
                best = v;
                p = r;
            }
        }
        max_pivot = max_pivot.max(best);
        if best <= 1e-11 * max_pivot || best == 0.0 || best.is_nan() {
            return None;
        }
        if p != col {
            m.swap_rows(p, col);
            x.swap_rows(p, col);
        }
        let pivot = m[(col, col)];
        for r in col + 1..k {
            let f = m[(r, col)] / pivot;
            if f != 0.0 {
                for c in col..k {
                    m[(r, c)] -= f * m[(col, c)];
                }
                x[r] -= f * x[col];
            }
        }
    }
    for col in (0..k).rev() {
        let mut v = x[col];
        for c in col + 1..k {
            v -= m[(col, c)] * x[c];
        }
        x[col] = v / m[(col, col)];
    }
    Some(x)
}

/// Scale each row to unit ∞-norm (and its right-hand side with it).
fn equilibrate(a: &mut Mat8, rhs: &mut MotorVector) {
    for i in 0..MAX_MOTORS {
        let m = a.row(i).amax();
        if m > 0.0 {
            let s = 1.0 / m;
            a.row_mut(i).scale_mut(s);
            rhs[i] *= s;
        }
    }
}

fn rows_submatrix(
    phys: &SMatrix<f64, 4, MAX_MOTORS>,
    keep: &[usize],
    cols: &[usize],
) -> DMatrix<f64> {
    let mut m = DMatrix::from_fn(keep.len(), cols.len(), |i, j| phys[(keep[i], cols[j])]);
    for mut row in m.row_iter_mut() {
        let s = row.amax();
        if s > 0.0 {
            row /= s;
        }
    }
    m
}

fn motor_list(zero_based: &[usize]) -> String {
    let v: Vec<String> = zero_based.iter().map(|j| (j + 1).to_string()).collect();
    format!("{{{}}}", v.join(","))
}

/// Rank of the chosen rows by Gram–Schmidt on the rows scaled to unit norm.
pub fn rank_of_rows(rows: &SMatrix<f64, 4, MAX_MOTORS>, which: &[usize]) -> usize {
    let mut basis = [[0.0f64; MAX_MOTORS]; 4];
    let mut rank = 0;
    for &i in which {
        let mut v = [0.0f64; MAX_MOTORS];
        let mut n2 = 0.0;
        for (j, vj) in v.iter_mut().enumerate() {
            *vj = rows[(i, j)];
            n2 += *vj * *vj;
        }
        if n2 == 0.0 {
            continue;
        }
        let inv = 1.0 / n2.sqrt();
        v.iter_mut().for_each(|x| *x *= inv);
        // Gram–Schmidt twice against the kept rows
        for _ in 0..2 {
            for q in &basis[..rank] {
                let d: f64 = v.iter().zip(q).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(q).for_each(|(a, b)| *a -= d * b);
            }
        }
        let r = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if r > RANK_TOL {
            v.iter_mut().for_each(|x| *x /= r);
            basis[rank] = v;
            rank += 1;
        }
    }
    rank
}

/// The realizable input with the largest margin `t` from both limits:
/// maximize t subject to the kept physical rows `P u = b` and
/// `u_min + t ≤ u_j ≤ u_max − t` for every remaining motor (an LP in the null
/// space of P). Errors say why none exists.
fn largest_margin(
    phys: &SMatrix<f64, 4, MAX_MOTORS>,
    b: &[f64; 4],
    keep: &[usize],
    remaining: &[usize],
    u_min: f64,
    u_max: f64,
) -> Result<MotorVector, String> {
    use microlp::{ComparisonOp, OptimizationDirection, Problem};
    // v_j = (u_j − u_min)/Δ ∈ [0, 1] when realizable; allow a wider box so the
    // optimum measures how far from realizable a fault set is.
    let delta = u_max - u_min;
    let solve = || {
        let mut lp = Problem::new(OptimizationDirection::Maximize);
        let vars: Vec<_> = remaining
            .iter()
            .map(|_| lp.add_var(0.0, (-10.0, 11.0)))
            .collect();
        let t = lp.add_var(1.0, (-10.0, 0.5));
        for &i in keep {
            let coeffs: Vec<f64> = remaining.iter().map(|&j| phys[(i, j)] * delta).collect();
            let rhs = b[i] - u_min * remaining.iter().map(|&j| phys[(i, j)]).sum::<f64>();
            let s = coeffs.iter().fold(0.0f64, |m, c| m.max(c.abs()));
            if s == 0.0 {
                continue;
            }
            let expr: Vec<_> = vars
                .iter()
                .zip(&coeffs)
                .map(|(&v, &c)| (v, c / s))
                .collect();
            lp.add_constraint(expr.as_slice(), ComparisonOp::Eq, rhs / s);
        }
        for &v in &vars {
            lp.add_constraint([(v, 1.0), (t, -1.0)], ComparisonOp::Ge, 0.0);
            lp.add_constraint([(v, 1.0), (t, 1.0)], ComparisonOp::Le, 1.0);
        }
        lp.solve().map(|sol| {
            let v: Vec<f64> = vars.iter().map(|&x| *sol.var_value(x)).collect();
            (v, *sol.var_value(t))
        })
    };
    let (v, t) = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve)) {
        Ok(Ok(x)) => x,
        Ok(Err(e)) => return Err(format!("no input satisfies the physical rows ({e})")),
        Err(_) => return Err("the margin LP failed numerically".into()),
    };
    if t < -1e-9 {
        return Err(format!(
            "no motor inputs within [u_min, u_max] = [{u_min:.4e}, {u_max:.4e}] rpm² realize the flight state: the best one exceeds a limit by {:.4e} rpm²",
            -t * delta
        ));
    }
    let mut u = MotorVector::zeros();
    for (k, &j) in remaining.iter().enumerate() {
        u[j] = u_min + v[k] * delta;
    }
    // polish onto P u = b exactly (least-norm correction in the remaining motors)
    let pk = DMatrix::from_fn(keep.len(), remaining.len(), |i, j| {
        phys[(keep[i], remaining[j])]
    });
    let uk = nalgebra::DVector::from_iterator(remaining.len(), remaining.iter().map(|&j| u[j]));
    let bk = nalgebra::DVector::from_iterator(keep.len(), keep.iter().map(|&i| b[i]));
    let resid = &bk - &pk * &uk;
    let gram = &pk * pk.transpose();
    if let Some(corr) = gram.lu().solve(&resid) {
        let du = pk.transpose() * corr;
        for (k, &j) in remaining.iter().enumerate() {
            u[j] = (u[j] + du[k]).clamp(u_min, u_max);
        }
    }
    Ok(u)
}

/// Yaw acceleration (4.40) at an operating point (ẋ = 0) for inputs u: `ε1ᵀ Z(η) S_rot u`.
pub fn resulting_psi_ddot(
    frame: &Frame,
    fault_set: &FaultSet,
    theta: f64,
    phi: f64,
    u: &MotorVector,
) -> Option<f64> {
    let z = z_matrix(&frame.inertia(), theta, phi)?;
    let tau: Vector3<f64> = fault_set.delete_columns(frame.s_rot()) * u;
    Some((z * tau)[0])
}
