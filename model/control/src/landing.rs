//! The horizontal motion of a landing that cannot hold (beyond the thesis;
//! docs/partial_faults.md, "A landing that does not slide").
//!
//! A vehicle lands when a tilt direction is out of reach at its operating
//! point and nothing spins ([`FeedbackLaw::unreachable_tilt_directions`]):
//! the hexa adjacent pairs, whose hover puts the two motors beside the gap
//! at u_min. About that tilt axis the law can change the tilt rate one way
//! only, and nothing damps it (the rotors on the axis do not move
//! vertically, those beside the gap do not turn), so a push leaves a rate
//! that no input takes back and the tilt grows linearly: with the landing's
//! slow tilt poles alone, hexa {1, 2} from 10 m after a 0.02 rad push drifts
//! at −6 mrad/s and touches down at 5.9 m/s horizontally.
//!
//! Small tilts, thrust ≈ weight: the horizontal velocity along the heading
//! obeys `ẇ_θ = g δθ`, and across it `ẇ_φ = g δφ` with `w_φ = −v_left`
//! (the ZYX rotation of (2.7), B(x) e3 ≈ (θ, −φ, 1) in the heading's axes).
//! The guidance adds, to the law's reference, per tilt axis:
//!
//! - both directions in reach: a velocity loop, `δθ_ref = −k_v w` (clamped
//!   to ±`max_tilt`), as a position loop's inner velocity loop would;
//! - one direction only (sign σ): the tilt rate `q*` that, held to the
//!   touchdown in `T` s, brings `w` to 0 there, `w + g (δθ T + q* T²/2) = 0`,
//!   asked for only when the law can move the rate towards it (`σ (q* − q) >
//!   0`); otherwise nothing (the rate coasts). The tilt at touchdown
//!   `δθ + q* T` is kept within `max_touchdown_tilt`.
//!
//! So the one-sided axis is steered once, early, onto a straight line of
//! tilt that crosses the level at half time: the velocity it gains first it
//! loses after.

use crate::feedback::{FeedbackLaw, Reference};
use multirotor_thesis::dynamics::StateVector;

/// Gains and limits of the guidance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandingGuidanceParams {
    /// Velocity gain of a two-sided axis (rad per m/s).
    pub k_v: f64,
    /// Largest tilt reference of a two-sided axis (rad).
    pub max_tilt: f64,
    /// Largest tilt the one-sided axis may reach at touchdown (rad).
    pub max_touchdown_tilt: f64,
    /// The time to touchdown is taken as at least this (s).
    pub min_time: f64,
}

impl Default for LandingGuidanceParams {
    /// 0.03 rad per m/s (a velocity time constant of 1/(g k_v) ≈ 3.4 s,
    /// slower than the landing's tilt poles), 0.1 rad, 0.15 rad, 2 s.
    fn default() -> Self {
        LandingGuidanceParams {
            k_v: 0.03,
            max_tilt: 0.1,
            max_touchdown_tilt: 0.15,
            min_time: 2.0,
        }
    }
}

/// The tilt plane (δθ, δφ) of a law, split into what its inputs can move.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Split {
    /// Every direction both ways: a velocity loop on θ and on φ.
    Both,
    /// Along `t` both ways; along `n` only towards `n` (unit vectors in the
    /// (θ̈, φ̈) plane, `n ⊥ t`).
    OneSided { t: [f64; 2], n: [f64; 2] },
    /// Nothing to steer with.
    Neither,
}

/// The landing's horizontal guidance for one law (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandingGuidance {
    split: Split,
    op_tilt: [f64; 2],
    g: f64,
    params: LandingGuidanceParams,
}

impl LandingGuidance {
    /// The guidance for a law: the directions of (θ̈, φ̈) its remaining
    /// motors reach with thrust held, from the rows of G at the operating
    /// point. The motors inside their limits move both ways; with the thrust
    /// held their changes span the two-sided directions. A motor at u_min
    /// (the two beside the gap of a hexa adjacent pair) can only rise, the
    /// others giving back its thrust: the one side it adds.
    pub fn for_law(law: &FeedbackLaw, g: f64, params: LandingGuidanceParams) -> Self {
        let rows = law.accel_rows();
        let (u_min, u_max) = law.limits();
        let eps = 1e-6 * (u_max - u_min).abs().max(1.0);
        let rem = &law.gain.remaining;
        let free: Vec<usize> = rem
            .iter()
            .copied()
            .filter(|&j| law.op.u[j] > u_min + eps && law.op.u[j] < u_max - eps)
            .collect();
        let low: Vec<usize> = rem
            .iter()
            .copied()
            .filter(|&j| law.op.u[j] <= u_min + eps)
            .collect();
        let col = |j: usize| [rows[(1, j)], rows[(2, j)]];
        let thrust = |j: usize| rows[(3, j)];
        // the tilt accelerations of thrust-neutral changes of the free motors:
        // motor j against the first free motor, scaled to hold the thrust
        let mut span: Vec<[f64; 2]> = Vec::new();
        if let Some((&f0, others)) = free.split_first() {
            for &j in others {
                let k = if thrust(f0).abs() > 0.0 {
                    thrust(j) / thrust(f0)
                } else {
                    0.0
                };
                let (a, b) = (col(j), col(f0));
                span.push([a[0] - k * b[0], a[1] - k * b[1]]);
            }
        }
        let norm = |v: [f64; 2]| v[0].hypot(v[1]);
        let scale = span.iter().map(|&v| norm(v)).fold(0.0, f64::max);
        let mut t = [0.0; 2];
        let mut rank = 0;
        for &v in &span {
            let nv = norm(v);
            if nv <= 1e-9 * scale.max(1e-300) {
                continue;
            }
            if rank == 0 {
                t = [v[0] / nv, v[1] / nv];
                rank = 1;
            } else if (t[0] * v[1] - t[1] * v[0]).abs() > 1e-6 * nv {
                rank = 2;
                break;
            }
        }
        // the side a motor at u_min adds (its rise, the free motors giving its thrust back)
        let free_thrust: f64 = free.iter().map(|&j| thrust(j)).sum();
        let pushes: Vec<[f64; 2]> = low
            .iter()
            .map(|&p| {
                let k = if free_thrust.abs() > 0.0 {
                    thrust(p) / free_thrust
                } else {
                    0.0
                };
                let mut c = col(p);
                for &j in &free {
                    let cj = col(j);
                    c[0] -= k * cj[0];
                    c[1] -= k * cj[1];
                }
                c
            })
            .collect();
        let split = match rank {
            2 => Split::Both,
            1 => {
                let n0 = [-t[1], t[0]];
                let side: f64 = pushes.iter().map(|c| n0[0] * c[0] + n0[1] * c[1]).sum();
                if side.abs() <= 1e-9 * scale.max(1e-300) {
                    Split::Neither
                } else {
                    let s = side.signum();
                    Split::OneSided {
                        t,
                        n: [s * n0[0], s * n0[1]],
                    }
                }
            }
            _ => Split::Neither,
        };
        LandingGuidance {
            split,
            op_tilt: [law.op.x[1], law.op.x[2]],
            g,
            params,
        }
    }

    /// Is some tilt direction one-sided (what the guidance is for)?
    pub fn is_one_sided(&self) -> bool {
        matches!(self.split, Split::OneSided { .. })
    }

    /// `r` with the horizontal guidance at the state `s`, `time_to_touchdown`
    /// s before the landing reference reaches the ground.
    pub fn reference(
        &self,
        s: &StateVector,
        time_to_touchdown: f64,
        mut r: Reference,
    ) -> Reference {
        let (sp, cp) = s[0].sin_cos();
        let (vx, vy) = (s[9], s[10]);
        // ẇ = g δ(θ, φ): along the heading and against its left
        let w = [cp * vx + sp * vy, sp * vx - cp * vy];
        let x = [s[1] - self.op_tilt[0], s[2] - self.op_tilt[1]];
        let q = [s[4], s[5]];
        let g = self.g;
        let k_v = self.params.k_v;
        let m = self.params.max_tilt;
        match self.split {
            Split::Both => {
                for (tilt, w) in r.tilt.iter_mut().zip(w) {
                    *tilt = (-k_v * w).clamp(-m, m);
                }
            }
            Split::OneSided { t, n } => {
                let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
                let tt = time_to_touchdown.max(self.params.min_time);
                // along t: a velocity loop
                let x_t = (-k_v * dot(w, t)).clamp(-m, m);
                // along n: the rate that brings w·n to 0 at touchdown, if the law can move towards it
                let (x_n, q_n, w_n) = (dot(x, n), dot(q, n), dot(w, n));
                let mt = self.params.max_touchdown_tilt;
                let q_star = (-2.0 * (w_n + g * x_n * tt) / (g * tt * tt))
                    .clamp((-mt - x_n) / tt, (mt - x_n) / tt);
                // the law can only raise the rate along n: asked for only then
                // (asking the other way would have the saturation give up the
                // other rows for what no motor can do)
                let q_ref = if q_star > q_n { q_star } else { q_n };
                for k in 0..2 {
                    r.tilt[k] = x_t * t[k] + x_n * n[k];
                    r.tilt_rate[k] = q_ref * n[k];
                }
            }
            Split::Neither => {}
        }
        r
    }
}
