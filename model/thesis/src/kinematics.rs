//! Kinematics of the Tait–Bryan angles: the operator B and its derivatives
//! (2.6)–(2.9), the map ω_ẋ from Euler rates to the inertial angular velocity
//! (3.10)–(3.11) and its time derivative.
//!
//! Angles are `x = (ψ, θ, φ)` (yaw, pitch, roll), `η = (θ, φ)`.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// `B(ψ, θ, φ) = R_ψ R_θ R_φ`, (2.6): body coordinates → inertial coordinates.
pub fn b_matrix(x: &Vector3<f64>) -> Matrix3<f64> {
    b_of(x[0].sin_cos(), x[1].sin_cos(), x[2].sin_cos())
}

/// [`b_matrix`] from the sines and cosines `(sin, cos)` of ψ, θ, φ.
fn b_of((sp, cp): (f64, f64), (st, ct): (f64, f64), (sf, cf): (f64, f64)) -> Matrix3<f64> {
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// `R_ψ`, (2.7).
pub fn r_psi(psi: f64) -> Matrix3<f64> {
    let (s, c) = psi.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// `R_θ`, (2.8).
pub fn r_theta(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// `R_φ`, (2.9).
pub fn r_phi(phi: f64) -> Matrix3<f64> {
    let (s, c) = phi.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Derivatives of the elementary rotations with respect to their angle.
fn dr_psi(psi: f64) -> Matrix3<f64> {
    let (s, c) = psi.sin_cos();
    Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0)
}
fn dr_theta(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(-s, 0.0, c, 0.0, 0.0, 0.0, -c, 0.0, -s)
}
fn dr_phi(phi: f64) -> Matrix3<f64> {
    let (s, c) = phi.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s)
}

/// `∂B/∂x_k`, k = 0 (ψ), 1 (θ), 2 (φ).
pub fn b_partial(x: &Vector3<f64>, k: usize) -> Matrix3<f64> {
    let (p, t, f) = (x[0], x[1], x[2]);
    match k {
        0 => dr_psi(p) * r_theta(t) * r_phi(f),
        1 => r_psi(p) * dr_theta(t) * r_phi(f),
        _ => r_psi(p) * r_theta(t) * dr_phi(f),
    }
}

/// `Ḃ(x, ẋ) = Σ_k ∂B/∂x_k ẋ_k` (the time derivative of B used in (3.22)).
pub fn b_dot(x: &Vector3<f64>, xdot: &Vector3<f64>) -> Matrix3<f64> {
    b_partial(x, 0) * xdot[0] + b_partial(x, 1) * xdot[1] + b_partial(x, 2) * xdot[2]
}

/// `ω_ẋ(ψ, θ)`, (3.11): Euler rates → inertial angular velocity ω, (3.10).
pub fn omega_xdot(psi: f64, theta: f64) -> Matrix3<f64> {
    let (sp, cp) = psi.sin_cos();
    let (st, ct) = theta.sin_cos();
    Matrix3::new(0.0, -sp, ct * cp, 0.0, cp, ct * sp, 1.0, 0.0, -st)
}

/// `ω̇_ẋ(ψ, θ, ψ̇, θ̇)`: the time derivative of (3.11).
pub fn omega_xdot_dot(psi: f64, theta: f64, psi_dot: f64, theta_dot: f64) -> Matrix3<f64> {
    let (sp, cp) = psi.sin_cos();
    let (st, ct) = theta.sin_cos();
    Matrix3::new(
        0.0,
        -cp * psi_dot,
        -st * cp * theta_dot - ct * sp * psi_dot,
        0.0,
        -sp * psi_dot,
        -st * sp * theta_dot + ct * cp * psi_dot,
        0.0,
        0.0,
        -ct * theta_dot,
    )
}

/// `E(η) = Bᵀ ω_ẋ`: Euler rates → body angular velocity, `Ω = E ẋ` (2.15), (3.9).
/// Independent of ψ.
pub fn body_rate_matrix(theta: f64, phi: f64) -> Matrix3<f64> {
    let (st, ct) = theta.sin_cos();
    let (sf, cf) = phi.sin_cos();
    Matrix3::new(-st, 0.0, 1.0, ct * sf, cf, 0.0, ct * cf, -sf, 0.0)
}

/// The attitude `B(x) = R_ψ R_θ R_φ` of (2.6)–(2.9) as a unit quaternion
/// `[w, x, y, z]` (body → inertial, the Hamilton convention ROS uses), with
/// `w ≥ 0`.
pub fn attitude_quaternion(x: &[f64; 3]) -> [f64; 4] {
    let b = Rotation3::from_matrix_unchecked(b_matrix(&Vector3::from(*x)));
    let q = UnitQuaternion::from_rotation_matrix(&b);
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    [s * q.w, s * q.i, s * q.j, s * q.k]
}

/// The rotation matrix of a unit quaternion `(w, x, y, z)` (body → inertial):
/// the inverse of [`attitude_quaternion`], B of (2.6) for any attitude.
pub fn rotation(q: &[f64]) -> Matrix3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// The body angular velocity `Ω = (p, q, r) = B(x)ᵀ ω_ẋ(ψ, θ) ẋ` (rad/s):
/// the inertial angular velocity ω = ω_ẋ ẋ of (3.10)–(3.11) in body
/// coordinates, B of (2.6)–(2.9).
pub fn body_rates(x: &[f64; 3], xdot: &[f64; 3]) -> [f64; 3] {
    let w =
        b_matrix(&Vector3::from(*x)).transpose() * (omega_xdot(x[0], x[1]) * Vector3::from(*xdot));
    [w[0], w[1], w[2]]
}

/// [`b_matrix`] and [`body_rates`] together, from one sine and cosine of
/// each angle (the same values as the two apart).
pub fn rotation_and_body_rates(x: &[f64; 3], xdot: &[f64; 3]) -> (Matrix3<f64>, [f64; 3]) {
    let (sp, cp) = x[0].sin_cos();
    let (st, ct) = x[1].sin_cos();
    let b = b_of((sp, cp), (st, ct), x[2].sin_cos());
    let omega_xdot = Matrix3::new(0.0, -sp, ct * cp, 0.0, cp, ct * sp, 1.0, 0.0, -st);
    let w = b.transpose() * (omega_xdot * Vector3::from(*xdot));
    (b, [w[0], w[1], w[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_and_body_rates_are_the_two_apart() {
        for (x, xd) in [
            ([0.3, -0.4, 0.7], [1.0, -2.0, 0.5]),
            ([-2.0, 1.2, -0.1], [0.0, 3.0, -1.0]),
            ([3.0, 0.52, 0.35], [-4.0, 0.1, 7.0]),
        ] {
            let (b, w) = rotation_and_body_rates(&x, &xd);
            assert_eq!(b, b_matrix(&Vector3::from(x)));
            assert_eq!(w, body_rates(&x, &xd));
        }
    }

    fn xs() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.3, -0.4, 0.7),
            Vector3::new(-2.0, 1.2, -0.1),
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(3.0, 0.52, 0.35),
        ]
    }

    #[test]
    fn b_is_the_product_of_elementary_rotations_and_orthogonal() {
        for x in xs() {
            let b = b_matrix(&x);
            let prod = r_psi(x[0]) * r_theta(x[1]) * r_phi(x[2]);
            assert!((b - prod).norm() < 1e-15);
            assert!((b.transpose() * b - Matrix3::identity()).norm() < 1e-14);
            assert!((b.determinant() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn b_dot_is_b_times_the_cross_matrix_of_body_rates() {
        let xdot = Vector3::new(0.7, -1.1, 2.3);
        for x in xs() {
            let omega_body = body_rate_matrix(x[1], x[2]) * xdot;
            let expected = b_matrix(&x) * omega_body.cross_matrix();
            assert!((b_dot(&x, &xdot) - expected).norm() < 1e-13);
            // E = Bᵀ ω_ẋ, and det ω_ẋ = −cos θ (3.25)
            let e = b_matrix(&x).transpose() * omega_xdot(x[0], x[1]);
            assert!((e - body_rate_matrix(x[1], x[2])).norm() < 1e-14);
            assert!((omega_xdot(x[0], x[1]).determinant() + x[1].cos()).abs() < 1e-14);
        }
    }

    #[test]
    fn omega_xdot_dot_matches_finite_difference() {
        let (p, t, pd, td) = (0.4, -0.3, 1.3, -0.8);
        let h = 1e-6;
        let fd =
            (omega_xdot(p + pd * h, t + td * h) - omega_xdot(p - pd * h, t - td * h)) / (2.0 * h);
        assert!((fd - omega_xdot_dot(p, t, pd, td)).norm() < 1e-8);
        // (3.10): ω = ω_ẋ ẋ written out
        let xd = Vector3::new(pd, td, 0.9);
        let w = omega_xdot(p, t) * xd;
        let w310 = Vector3::new(
            -td * p.sin() + 0.9 * t.cos() * p.cos(),
            td * p.cos() + 0.9 * t.cos() * p.sin(),
            pd - 0.9 * t.sin(),
        );
        assert!((w - w310).norm() < 1e-15);
    }

    /// The quaternion of B against an independent construction: the
    /// product of the elementary rotations' quaternions about e3, e2, e1
    /// (half angles), and against B itself acting on vectors.
    #[test]
    fn attitude_quaternion_is_b() {
        for x in xs() {
            let [w, qx, qy, qz] = attitude_quaternion(&[x[0], x[1], x[2]]);
            let q = nalgebra::Quaternion::new(w, qx, qy, qz);
            assert!((q.norm() - 1.0).abs() < 1e-14);
            let half = |a: f64, axis: [f64; 3]| {
                let (s, c) = (0.5 * a).sin_cos();
                nalgebra::Quaternion::new(c, s * axis[0], s * axis[1], s * axis[2])
            };
            let prod = half(x[0], [0.0, 0.0, 1.0])
                * half(x[1], [0.0, 1.0, 0.0])
                * half(x[2], [1.0, 0.0, 0.0]);
            let same = (q - prod).norm().min((q + prod).norm());
            assert!(same < 1e-14, "{x:?}: {q:?} vs {prod:?}");
            let v = Vector3::new(0.3, -1.2, 2.0);
            let rotated = q * nalgebra::Quaternion::from_imag(v) * q.conjugate();
            assert!((rotated.imag() - b_matrix(&x) * v).norm() < 1e-14);
        }
    }

    /// Ω against an independent construction: Bᵀ Ḃ is the cross matrix of
    /// the body rates (differentiate Bᵀ B = I), with Ḃ from the partial
    /// derivatives of B.
    #[test]
    fn body_rates_are_the_vee_of_bt_b_dot() {
        let xdot = Vector3::new(0.7, -1.1, 2.3);
        for x in xs() {
            let s = b_matrix(&x).transpose() * b_dot(&x, &xdot);
            let vee = [s[(2, 1)], s[(0, 2)], s[(1, 0)]];
            let omega = body_rates(&[x[0], x[1], x[2]], &[xdot[0], xdot[1], xdot[2]]);
            for k in 0..3 {
                assert!(
                    (omega[k] - vee[k]).abs() < 1e-13,
                    "{x:?}: {omega:?} vs {vee:?}"
                );
            }
            // and at rest there is no rotation
            assert_eq!(body_rates(&[x[0], x[1], x[2]], &[0.0; 3]), [0.0; 3]);
        }
    }
}
