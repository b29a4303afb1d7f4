//! The state-feedback gain K of Theorem 7 (pole placement as docs/model.md
//! constructs it, or LQR), the closed-loop poles, and the controllability check.
//!
//! Pole placement: with `W` the rows of `G` of the controlled channels and
//! `J` the matching rows of `F`, `K = pinv(W) (J + T)`, where T puts `k_p` on
//! each channel's angle (or altitude) and `k_d` on its rate, so each channel
//! closes as `s² + k_d s + k_p` — the thesis's example (hexa, motor 1 failed,
//! poles −300, −150: k_p = 45000, k_d = 450) is this construction.

use nalgebra::{Complex, DMatrix, SMatrix};
use serde::{Deserialize, Serialize};

use crate::allocation::RowSet;
use crate::error::ModelError;
use crate::frame::MAX_MOTORS;
use crate::linearize::{
    controllability_rank, controllability_rank_with, controlled_states, Linearization, NX, NX_ROT,
};

/// K: one row per motor (failed motors' rows zero), one column per linearized state.
pub type GainMatrix = SMatrix<f64, MAX_MOTORS, NX>;

/// A pair of real closed-loop poles for one channel: `s² + k_d s + k_p`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PolePair(pub f64, pub f64);

impl PolePair {
    /// `(k_p, k_d) = (p1 p2, −(p1 + p2))`.
    pub fn gains(self) -> (f64, f64) {
        (self.0 * self.1, -(self.0 + self.1))
    }
    /// Reject a pair that is not two finite negative poles, naming the parameter.
    pub fn validate(self, name: &str) -> Result<(), ModelError> {
        if !(self.0.is_finite() && self.1.is_finite() && self.0 < 0.0 && self.1 < 0.0) {
            return Err(ModelError::InvalidParameter {
                name: name.into(),
                reason: format!(
                    "poles must be finite and negative, got {}, {}",
                    self.0, self.1
                ),
            });
        }
        Ok(())
    }
}

/// Per-axis poles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Poles {
    pub yaw: PolePair,
    pub pitch: PolePair,
    pub roll: PolePair,
    pub altitude: PolePair,
}

impl Poles {
    /// The same pair on every attitude axis.
    pub fn attitude(pair: PolePair, altitude: PolePair) -> Self {
        Poles {
            yaw: pair,
            pitch: pair,
            roll: pair,
            altitude,
        }
    }
    /// The thesis's chapter 6 poles: −300, −150 on every axis.
    pub fn thesis() -> Self {
        Self::attitude(PolePair(-300.0, -150.0), DEFAULT_ALTITUDE_POLES)
    }
    /// Defaults that keep a 1° disturbance on any axis of the hexa with motor 1
    /// failed inside `[0, 10000²] rpm²` without ever losing thrust, pitch or roll
    /// (see the test `default_poles_keep_one_degree_within_limits`): pitch and roll
    /// −20, −10 (an attitude loop of ~10 rad/s, what real motors with a 20–50 ms lag
    /// can follow); yaw −4, −2 (the weakest axis: k_M/(ℓ k_F) ≈ 0.067 of the tilt
    /// authority, and motor 4 sits at u = 0, so yaw is given up first in one
    /// direction); altitude −4, −2.
    pub fn default_poles() -> Self {
        Poles {
            yaw: PolePair(-4.0, -2.0),
            pitch: PolePair(-20.0, -10.0),
            roll: PolePair(-20.0, -10.0),
            altitude: DEFAULT_ALTITUDE_POLES,
        }
    }
    /// The attitude poles as the six values [`Poles::parse`] reads (yaw,
    /// pitch, roll pairs).
    pub fn attitude_list(&self) -> Vec<f64> {
        vec![
            self.yaw.0,
            self.yaw.1,
            self.pitch.0,
            self.pitch.1,
            self.roll.0,
            self.roll.1,
        ]
    }
    /// Parse `-300,-150` (all attitude axes) or six values (yaw, pitch, roll pairs).
    pub fn parse(list: &[f64], altitude: PolePair) -> Result<Self, ModelError> {
        let p = match list {
            [a, b] => Self::attitude(PolePair(*a, *b), altitude),
            [a, b, c, d, e, f] => Poles {
                yaw: PolePair(*a, *b),
                pitch: PolePair(*c, *d),
                roll: PolePair(*e, *f),
                altitude,
            },
            _ => {
                return Err(ModelError::InvalidParameter {
                    name: "poles".into(),
                    reason: format!(
                        "give 2 poles (every attitude axis) or 6 (yaw, pitch, roll pairs), got {}",
                        list.len()
                    ),
                })
            }
        };
        p.validate()?;
        Ok(p)
    }
    pub fn validate(&self) -> Result<(), ModelError> {
        self.yaw.validate("poles (yaw)")?;
        self.pitch.validate("poles (pitch)")?;
        self.roll.validate("poles (roll)")?;
        self.altitude.validate("altitude_poles")
    }
}

/// Default altitude poles (−4, −2): slow enough for the thrust margin left after a fault.
pub const DEFAULT_ALTITUDE_POLES: PolePair = PolePair(-4.0, -2.0);

/// LQR weights: diagonal Q over (ψ, θ, φ, ψ̇, θ̇, φ̇, r3, ṙ3) and R on the
/// inputs as fractions of u_max (δu / u_max).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LqrWeights {
    pub q: [f64; NX],
    pub r: f64,
}

impl LqrWeights {
    /// Weights for the spinning operating point (Bryson's rule): 0.01 rad of
    /// tilt, 0.1 rad/s of tilt rate, 0.1 m and 0.3 m/s of altitude error cost as
    /// much as δu = 0.1 u_max (R = 100 on δu/u_max).
    pub fn spinning() -> Self {
        LqrWeights {
            q: [0.0, 1e4, 1e4, 0.0, 1e2, 1e2, 1e2, 1e1],
            r: 100.0,
        }
    }
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.q.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(ModelError::InvalidParameter {
                name: "lqr_q".into(),
                reason: format!("weights must be finite and ≥ 0, got {:?}", self.q),
            });
        }
        if !(self.r.is_finite() && self.r > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "lqr_r".into(),
                reason: format!("must be finite and > 0, got {}", self.r),
            });
        }
        Ok(())
    }
}

/// How K is designed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum GainDesign {
    Poles(Poles),
    Lqr(LqrWeights),
}

impl GainDesign {
    /// The design from the lists a user gives (node parameters or command
    /// line): `poles`, two values (every attitude axis) or six (yaw, pitch,
    /// roll pairs); `altitude_poles`, two values; and with `lqr` =
    /// `Some((q, r))` LQR instead, with the eight state weights `q` (ψ θ φ ψ̇
    /// θ̇ φ̇ r3 ṙ3) and the input weight `r`. Everything given is validated,
    /// the poles also when LQR is chosen. Errors name the parameter
    /// (`poles`, `altitude_poles`, `lqr_q`, `lqr_r`).
    pub fn parse(
        poles: &[f64],
        altitude_poles: &[f64],
        lqr: Option<(&[f64], f64)>,
    ) -> Result<GainDesign, ModelError> {
        let altitude = match altitude_poles {
            [a, b] => PolePair(*a, *b),
            other => {
                return Err(ModelError::InvalidParameter {
                    name: "altitude_poles".into(),
                    reason: format!("needs 2 values, got {}", other.len()),
                })
            }
        };
        let poles = Poles::parse(poles, altitude)?;
        let Some((q, r)) = lqr else {
            return Ok(GainDesign::Poles(poles));
        };
        let q: [f64; NX] = q.try_into().map_err(|_| ModelError::InvalidParameter {
            name: "lqr_q".into(),
            reason: format!("needs {NX} values, got {}", q.len()),
        })?;
        let w = LqrWeights { q, r };
        w.validate()?;
        Ok(GainDesign::Lqr(w))
    }

    /// `pole placement` or `LQR`.
    pub fn label(&self) -> &'static str {
        match self {
            GainDesign::Poles(_) => "pole placement",
            GainDesign::Lqr(_) => "LQR",
        }
    }
}

/// The designed gain and what is known about the closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct Gain {
    /// K (motors × states); `δu = −K δX` (Theorem 8).
    pub k: GainMatrix,
    /// Linearized states the gain acts on.
    pub states: Vec<usize>,
    /// Remaining motors (0-based): the rows of K that can be non-zero.
    pub remaining: Vec<usize>,
    /// Rank of the scaled controllability matrix over `states`.
    pub rank: usize,
    /// Eigenvalues of `F − G K` over the states the loop closes (6 without
    /// altitude hold, 8 with): uncontrolled ones (yaw in type II) stay at 0.
    pub poles: Vec<Complex<f64>>,
    pub altitude_hold: bool,
}

impl Gain {
    /// K restricted to the remaining motors and the loop's states, row-major,
    /// as the thesis prints it (e.g. 5 × 6 for the hexa with one motor failed).
    pub fn reduced(&self) -> (usize, usize, Vec<f64>) {
        let cols = if self.altitude_hold { NX } else { NX_ROT };
        let mut v = Vec::with_capacity(self.remaining.len() * cols);
        for &j in &self.remaining {
            for c in 0..cols {
                v.push(self.k[(j, c)]);
            }
        }
        (self.remaining.len(), cols, v)
    }
    /// Is every closed-loop pole of the controlled states in the left half plane?
    pub fn is_stable(&self) -> bool {
        self.poles.iter().all(|p| p.re < 0.0)
    }
}

/// Channel of the pole-placement construction: (angle/altitude state, rate state).
fn channel(state: usize) -> (usize, usize) {
    match state {
        0 | 3 => (0, 3),
        1 | 4 => (1, 4),
        2 | 5 => (2, 5),
        _ => (6, 7),
    }
}

/// Design K at a linearization for the rows an allocation kept.
pub fn design(
    lin: &Linearization,
    rows: RowSet,
    design: &GainDesign,
    altitude_hold: bool,
) -> Result<Gain, ModelError> {
    if lin.op.is_spinning() {
        return design_spinning(lin, design, altitude_hold);
    }
    let states = controlled_states(rows, altitude_hold);
    let rank = controllability_rank(lin, &states);
    if rank < states.len() {
        return Err(ModelError::Uncontrollable {
            rank,
            required: states.len(),
            reason: format!(
                "the remaining motors {:?} cannot move every controlled state",
                lin.remaining.iter().map(|j| j + 1).collect::<Vec<_>>()
            ),
        });
    }
    let k = match design {
        GainDesign::Poles(p) => {
            p.validate()?;
            pole_placement(lin, &states, p)?
        }
        GainDesign::Lqr(w) => {
            w.validate()?;
            let k0 = pole_placement(lin, &states, &Poles::default_poles())?;
            lqr(lin, &states, w, &k0)?
        }
    };
    Ok(gain(lin, k, states, rank, altitude_hold))
}

/// The states a spinning operating point controls: pitch and roll (both:
/// the gyroscopic coupling of the spin reaches the tilt axis the motors do not
/// torque directly, case (D)), and altitude when held. Yaw is left to the drag.
pub fn spinning_states(altitude_hold: bool) -> Vec<usize> {
    let mut s = vec![1, 2, 4, 5];
    if altitude_hold {
        s.extend([6, 7]);
    }
    s
}

/// K at a spinning operating point (ψ̇* ≠ 0, the steady type II spin with drag):
/// Theorem 7 over θ, φ (and altitude) with only the motors that can move both
/// ways ([`Linearization::two_sided_motors`]; a motor the operating point puts
/// at u_min stays there), then LQR ([`LqrWeights::spinning`] unless LQR
/// weights are given: with fewer inputs than channels the per-axis pole
/// placement has no solution).
fn design_spinning(
    lin: &Linearization,
    design: &GainDesign,
    altitude_hold: bool,
) -> Result<Gain, ModelError> {
    let states = spinning_states(altitude_hold);
    let inputs = lin.two_sided_motors();
    let rank = controllability_rank_with(lin, &states, &inputs);
    if rank < states.len() {
        return Err(ModelError::Uncontrollable {
            rank,
            required: states.len(),
            reason: format!(
                "at the spin ψ̇* = {:.4} rad/s the motors {:?} that can move both ways cannot move every controlled state",
                lin.op.xdot[0],
                inputs.iter().map(|j| j + 1).collect::<Vec<_>>()
            ),
        });
    }
    let w = match design {
        GainDesign::Lqr(w) => *w,
        GainDesign::Poles(p) => {
            p.validate()?;
            LqrWeights::spinning()
        }
    };
    w.validate()?;
    let k = lqr_inputs(lin, &states, &w, &inputs, None)?;
    Ok(gain(lin, k, states, rank, altitude_hold))
}

/// `K = pinv(W) (J + T)` over the controlled channels.
/// The [`Gain`] of `k` over `states`, with the closed-loop poles of the
/// rotation (and altitude, with `altitude_hold`) states.
fn gain(
    lin: &Linearization,
    k: GainMatrix,
    states: Vec<usize>,
    rank: usize,
    altitude_hold: bool,
) -> Gain {
    let loop_states: Vec<usize> = if altitude_hold {
        (0..NX).collect()
    } else {
        (0..NX_ROT).collect()
    };
    let poles = closed_loop_poles(lin, &k, &loop_states);
    Gain {
        k,
        states,
        remaining: lin.remaining.clone(),
        rank,
        poles,
        altitude_hold,
    }
}

fn pole_placement(
    lin: &Linearization,
    states: &[usize],
    p: &Poles,
) -> Result<GainMatrix, ModelError> {
    let mut chans: Vec<(usize, usize)> = states.iter().map(|&s| channel(s)).collect();
    chans.dedup();
    let m = lin.remaining.len();
    let nc = chans.len();
    let w = DMatrix::from_fn(nc, m, |i, j| lin.g[(chans[i].1, lin.remaining[j])]);
    let mut jt = DMatrix::from_fn(nc, NX, |i, c| lin.f[(chans[i].1, c)]);
    for (i, &(pos, rate)) in chans.iter().enumerate() {
        let pair = match pos {
            0 => p.yaw,
            1 => p.pitch,
            2 => p.roll,
            _ => p.altitude,
        };
        let (kp, kd) = pair.gains();
        jt[(i, pos)] += kp;
        jt[(i, rate)] += kd;
    }
    // zero the columns of states the loop does not close
    for c in 0..NX {
        if !states.contains(&c) {
            for i in 0..nc {
                jt[(i, c)] = 0.0;
            }
        }
    }
    // pinv of the row-scaled W (entries ~1e-6 per rpm²)
    let scale: Vec<f64> = (0..nc).map(|i| w.row(i).amax().max(1e-300)).collect();
    let ws = DMatrix::from_fn(nc, m, |i, j| w[(i, j)] / scale[i]);
    let wpinv = nalgebra::linalg::SVD::try_new(ws, true, true, 1e-15, 100_000)
        .ok_or_else(|| ModelError::Singular("SVD of W did not converge".into()))?
        .pseudo_inverse(1e-12)
        .map_err(|e| ModelError::Singular(e.to_string()))?;
    let jts = DMatrix::from_fn(nc, NX, |i, c| jt[(i, c)] / scale[i]);
    let kr = wpinv * jts;
    let mut k = GainMatrix::zeros();
    for (r, &j) in lin.remaining.iter().enumerate() {
        for c in 0..NX {
            k[(j, c)] = kr[(r, c)];
        }
    }
    Ok(k)
}

/// Eigenvalues of `F − G K` over `states`.
pub fn closed_loop_poles(
    lin: &Linearization,
    k: &GainMatrix,
    states: &[usize],
) -> Vec<Complex<f64>> {
    let n = states.len();
    let acl = lin.f - lin.g * k;
    let a = DMatrix::from_fn(n, n, |i, j| acl[(states[i], states[j])]);
    eigenvalues(a)
}

/// Eigenvalues by a Schur decomposition with a bounded number of iterations
/// (NaN when it does not converge), sorted by real part.
pub fn eigenvalues(a: DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = a.nrows();
    // balance the scale so the QR iteration's tolerance is meaningful
    let scale = a.amax().max(1e-300);
    match nalgebra::linalg::Schur::try_new(a / scale, 1e-14, 100_000) {
        Some(schur) => {
            let mut ev: Vec<Complex<f64>> = schur
                .complex_eigenvalues()
                .iter()
                .map(|z| z * scale)
                .collect();
            ev.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
            ev
        }
        None => vec![Complex::new(f64::NAN, f64::NAN); n],
    }
}

/// Continuous LQR over the controlled states by Kleinman's iteration
/// (Newton on the Riccati equation), started from a stabilizing pole-placement gain.
fn lqr(
    lin: &Linearization,
    states: &[usize],
    w: &LqrWeights,
    k0: &GainMatrix,
) -> Result<GainMatrix, ModelError> {
    lqr_inputs(lin, states, w, &lin.remaining, Some(k0))
}

/// Solve `A P + P Aᵀ = C` by Kronecker products (n ≤ 8).
fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let kron = eye.kronecker(a) + a.kronecker(&eye);
    let vc = DMatrix::from_column_slice(n * n, 1, c.as_slice());
    let vp = kron.lu().solve(&vc)?;
    let p = DMatrix::from_column_slice(n, n, vp.as_slice());
    Some((&p + p.transpose()) * 0.5)
}

/// LQR over `states` with the motors `inputs` by Kleinman's iteration, from
/// `k0` or, without one, from Bass's stabilizing gain `K0 = Gᵀ P⁻¹` with
/// `(F + βI) P + P (F + βI)ᵀ = 2 G Gᵀ`, β above every eigenvalue's real part
/// (Armstrong, "An extension of Bass' algorithm for stabilizing linear
/// continuous constant systems", IEEE TAC 20(1), 1975).
fn lqr_inputs(
    lin: &Linearization,
    states: &[usize],
    w: &LqrWeights,
    inputs: &[usize],
    k0: Option<&GainMatrix>,
) -> Result<GainMatrix, ModelError> {
    let n = states.len();
    let m = inputs.len();
    if n == 0 || m == 0 {
        return Err(ModelError::Uncontrollable {
            rank: 0,
            required: n,
            reason: "no motor can move both ways".into(),
        });
    }
    let u_ref = lin.op.u.amax().max(1.0);
    let f = DMatrix::from_fn(n, n, |i, j| lin.f[(states[i], states[j])]);
    let g = DMatrix::from_fn(n, m, |i, j| lin.g[(states[i], inputs[j])] * u_ref);
    let q = DMatrix::from_fn(n, n, |i, j| if i == j { w.q[states[i]] } else { 0.0 });
    let r_inv = 1.0 / w.r;
    let mut k = match k0 {
        Some(k0) => DMatrix::from_fn(m, n, |i, j| k0[(inputs[i], states[j])] / u_ref),
        None => {
            let beta = 1.0 + f.norm();
            let a = &f + DMatrix::<f64>::identity(n, n) * beta;
            let c = &g * g.transpose() * 2.0;
            let p = lyapunov(&a, &c)
                .ok_or_else(|| ModelError::Singular("Bass's Lyapunov equation".into()))?;
            let p_inv = p
                .try_inverse()
                .ok_or_else(|| ModelError::Singular("Bass's P is singular".into()))?;
            g.transpose() * p_inv
        }
    };
    let eye = DMatrix::<f64>::identity(n, n);
    for _ in 0..60 {
        let a = &f - &g * &k;
        let at = a.transpose();
        let rhs = -(&q + k.transpose() * &k * w.r);
        // (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(P) = vec(rhs)
        let kron = eye.kronecker(&at) + at.kronecker(&eye);
        let vec_rhs = DMatrix::from_column_slice(n * n, 1, rhs.as_slice());
        let vp = kron
            .lu()
            .solve(&vec_rhs)
            .ok_or_else(|| ModelError::Singular("Lyapunov equation of the LQR iteration".into()))?;
        let p = DMatrix::from_column_slice(n, n, vp.as_slice());
        let p = (&p + p.transpose()) * 0.5;
        let k_next = g.transpose() * &p * r_inv;
        let change = (&k_next - &k).norm() / k_next.norm().max(1e-300);
        k = k_next;
        if change < 1e-12 {
            break;
        }
    }
    let mut out = GainMatrix::zeros();
    for (r, &j) in inputs.iter().enumerate() {
        for (c, &s) in states.iter().enumerate() {
            // v = δu / u_ref = −k δX, so δu = −(u_ref k) δX
            out[(j, s)] = k[(r, c)] * u_ref;
        }
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::Singular(
            "the LQR iteration did not converge".into(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_design_parse() {
        let alt = [-4.0, -2.0];
        match GainDesign::parse(&[-30.0, -15.0], &alt, None).unwrap() {
            GainDesign::Poles(p) => {
                assert_eq!(p.yaw, PolePair(-30.0, -15.0));
                assert_eq!(p.roll, PolePair(-30.0, -15.0));
                assert_eq!(p.altitude, DEFAULT_ALTITUDE_POLES);
            }
            other => panic!("{other:?}"),
        }
        let six = [-4.0, -2.0, -20.0, -10.0, -20.0, -10.0];
        assert_eq!(
            GainDesign::parse(&six, &alt, None).unwrap(),
            GainDesign::Poles(Poles::default_poles())
        );
        let q = [1.0; NX];
        assert_eq!(
            GainDesign::parse(&six, &alt, Some((&q, 5.0))).unwrap(),
            GainDesign::Lqr(LqrWeights { q, r: 5.0 })
        );
        let name = |r: Result<GainDesign, ModelError>| match r {
            Err(ModelError::InvalidParameter { name, .. }) => name,
            other => panic!("{other:?}"),
        };
        assert_eq!(name(GainDesign::parse(&[-1.0], &alt, None)), "poles");
        assert_eq!(
            name(GainDesign::parse(&[1.0, -2.0], &alt, None)),
            "poles (yaw)"
        );
        assert_eq!(
            name(GainDesign::parse(&six, &[-1.0], None)),
            "altitude_poles"
        );
        assert_eq!(
            name(GainDesign::parse(&six, &alt, Some((&q[..3], 1.0)))),
            "lqr_q"
        );
        assert_eq!(
            name(GainDesign::parse(&six, &alt, Some((&q, 0.0)))),
            "lqr_r"
        );
        // the poles are checked also when LQR is chosen
        assert_eq!(
            name(GainDesign::parse(&[5.0, 1.0], &alt, Some((&q, 1.0)))),
            "poles (yaw)"
        );
    }
}
