//! A relaxed hover for the hexa adjacent pairs (docs/physics.md, "No relaxed
//! hover for the hexa adjacent pairs"): a steady spin about a body axis n
//! tilted by α from body E3 (azimuth β), at rate Ω, with the body's Euler
//! equation balanced, `S_rot u + τ_drag(Ω n, ω_i) − Ω n × I Ω n = 0`
//! (Theorem 1's rotation, (3.20)–(3.22), written in body rates; the drag of
//! `model/thesis/src/aero.rs`), and the weight carried along the spin axis,
//! `k_F Σ u cos α = m g` (the centre of mass's small circle neglected). For
//! each (α, β, Ω) on a grid the four inputs of hexa {1,2} solve these four
//! equations (the drag, which depends on √u, by fixed-point iteration); a
//! relaxed hover exists where they lie within `[u_min, u_max]`. Printed for
//! 0.1×, 0.25×, 0.5× and 1× the drag coefficients, over every α and within
//! the 10°: how many grid points are feasible and the best smallest
//! distance of an input from its limits.
//!
//! `cargo run --release -p multirotor_model --example relaxed_hover`

use multirotor_model::{Dynamics, FaultSet, Frame, FrameKind, MotorVector, RotorDrag};
use nalgebra::{Matrix4, Vector3, Vector4};

/// A relaxed hover found: (smallest distance from a limit, α, β, Ω, u).
type Found = (f64, f64, f64, f64, MotorVector);

fn main() {
    let kind = FrameKind::Hexa;
    let faults = FaultSet::new(kind, &[1, 2]).unwrap();
    let rem = faults.remaining_motors();
    for factor in [0.1, 0.25, 0.5, 1.0] {
        let frame = Frame::physical(kind)
            .with_drag(Some(RotorDrag::thesis_scaled().times(factor)))
            .unwrap();
        let p = *frame.params();
        let d = Dynamics::new(frame.clone(), faults).unwrap();
        let drag = d.drag().unwrap().clone();
        let s_rot = frame.s_rot();
        let inertia = frame.inertia();
        // [every α, α ≤ 10°]: feasible points and the best one
        let mut feasible = [0usize; 2];
        let mut best: [Option<Found>; 2] = [None, None];
        for ia in 1..90 {
            let alpha = (ia as f64).to_radians();
            for ib in 0..72 {
                let beta = (ib as f64 * 5.0).to_radians();
                let n = Vector3::new(
                    alpha.sin() * beta.cos(),
                    alpha.sin() * beta.sin(),
                    alpha.cos(),
                );
                for io in 1..=300 {
                    let omega = n * (io as f64 * 0.5);
                    let iw = Vector3::new(
                        inertia[0] * omega.x,
                        inertia[1] * omega.y,
                        inertia[2] * omega.z,
                    );
                    let gyro = omega.cross(&iw);
                    // the linear rows: body torques E1, E2, E3 and thrust
                    let a = Matrix4::from_fn(|i, j| if i < 3 { s_rot[(i, rem[j])] } else { p.k_f });
                    let Some(inv) = a.try_inverse() else { continue };
                    let mut u = MotorVector::zeros();
                    for &j in &rem {
                        u[j] = p.mass * p.g / (4.0 * p.k_f * alpha.cos());
                    }
                    let mut ok = false;
                    for _ in 0..30 {
                        let w = d.rotor_rad_s(&u);
                        let tau_d = drag.wrench(&Vector3::zeros(), &omega, &w).torque;
                        let rhs = gyro - tau_d;
                        let b = Vector4::new(rhs.x, rhs.y, rhs.z, p.mass * p.g / alpha.cos());
                        let x = inv * b;
                        let mut next = MotorVector::zeros();
                        for (k, &j) in rem.iter().enumerate() {
                            next[j] = x[k];
                        }
                        let change = (next - u).amax();
                        u = next;
                        if change < 1e-6 * p.u_max {
                            ok = true;
                            break;
                        }
                        if u.iter().any(|v| *v < -p.u_max) {
                            break;
                        }
                    }
                    if !ok {
                        continue;
                    }
                    let dist = rem
                        .iter()
                        .map(|&j| (u[j] - p.u_min).min(p.u_max - u[j]))
                        .fold(f64::INFINITY, f64::min);
                    if dist >= 0.0 {
                        for k in 0..2 {
                            if k == 1 && ia > 10 {
                                continue;
                            }
                            feasible[k] += 1;
                            if best[k].is_none_or(|b| dist > b.0) {
                                best[k] = Some((dist, alpha, beta, io as f64 * 0.5, u));
                            }
                        }
                    }
                }
            }
        }
        for (k, range) in ["α 1°–89°", "α ≤ 10°"].iter().enumerate() {
            match best[k] {
                None => println!(
                    "{factor}× drag, {range}: no relaxed hover on the grid (β every 5°, Ω 0.5–150 rad/s)"
                ),
                Some((dist, alpha, beta, om, u)) => println!(
                    "{factor}× drag, {range}: {} grid points within the limits; best smallest distance from a limit {:.3e} rpm² ({:.1} % of u_max) at α = {:.0}°, β = {:.0}°, Ω = {om} rad/s, u3..u6 = {:.3e} {:.3e} {:.3e} {:.3e}",
                    feasible[k],
                    dist,
                    100.0 * dist / p.u_max,
                    alpha.to_degrees(),
                    beta.to_degrees(),
                    u[2],
                    u[3],
                    u[4],
                    u[5]
                ),
            }
        }
    }
}
