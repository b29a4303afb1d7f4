//! Theorem 3: how the Euler angles follow the motor inputs near an operating
//! point, by the implicit function theorem: `dx/du = −H_x⁻¹ H_u` (4.9), with
//! `H(u, x) = (⟨ε_i, Z(η) S_rot u⟩, ⟨e_j, B S_tra u / m⟩, ⟨e3, −g e3 + B S_tra u / m⟩)` (4.7).

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::dynamics::{check_theta, z_matrix};
use crate::error::ModelError;
use crate::fault::FaultSet;
use crate::frame::{Frame, MotorVector, MAX_MOTORS};
use crate::kinematics::b_matrix;

/// `H(u, x)` of (4.7) for the rows ε_i (0-based, 0..3) and e_j (0-based, 0..2).
pub fn h_function(
    frame: &Frame,
    fault_set: &FaultSet,
    u: &MotorVector,
    x: &Vector3<f64>,
    i: usize,
    j: usize,
) -> Option<Vector3<f64>> {
    let p = frame.params();
    let z = z_matrix(&frame.inertia(), x[1], x[2])?;
    let torque = fault_set.delete_columns(frame.s_rot()) * u;
    let force = fault_set.delete_columns(frame.s_tra()) * u / p.mass;
    let a = b_matrix(x) * force;
    Some(Vector3::new((z * torque)[i], a[j], a[2] - p.g))
}

/// `dx/du = −H_x⁻¹ H_u` (4.9) at `(u, x)`: a 3 × 2p matrix (padded to 8 columns;
/// failed motors' columns zero). The affine estimate (4.10) is
/// `x(u) ≈ x̃ + dx/du (u − ũ)`; (4.12) prints `−dx/du`.
pub fn attitude_sensitivity(
    frame: &Frame,
    fault_set: &FaultSet,
    x: [f64; 3],
    u: &MotorVector,
    i: usize,
    j: usize,
) -> Result<SMatrix<f64, 3, MAX_MOTORS>, ModelError> {
    if i > 2 || j > 1 {
        return Err(ModelError::InvalidParameter {
            name: "rows of H".into(),
            reason: format!(
                "need 1 ≤ i ≤ 3 and 1 ≤ j ≤ 2 (got i = {}, j = {})",
                i + 1,
                j + 1
            ),
        });
    }
    check_theta(x[1])?;
    let x0 = Vector3::from(x);
    let sing = || ModelError::SingularAttitude { theta: x[1] };
    let mut hx = Matrix3::zeros();
    for k in 0..3 {
        let h = 1e-6;
        let mut xp = x0;
        let mut xm = x0;
        xp[k] += h;
        xm[k] -= h;
        let d = (h_function(frame, fault_set, u, &xp, i, j).ok_or_else(sing)?
            - h_function(frame, fault_set, u, &xm, i, j).ok_or_else(sing)?)
            / (2.0 * h);
        hx.set_column(k, &d);
    }
    let mut hu = SMatrix::<f64, 3, MAX_MOTORS>::zeros();
    for m in 0..frame.motors() {
        let mut e = MotorVector::zeros();
        e[m] = 1.0;
        // H is affine in u: H_u e_m = H(e_m) − H(0)
        let d = h_function(frame, fault_set, &e, &x0, i, j).ok_or_else(sing)?
            - h_function(frame, fault_set, &MotorVector::zeros(), &x0, i, j).ok_or_else(sing)?;
        hu.set_column(m, &d);
    }
    let hx_inv = hx.try_inverse().ok_or_else(|| {
        ModelError::Singular(format!(
            "H_x is singular at x = {x:?} for ε_{} and e_{}: choose other rows (Theorem 3)",
            i + 1,
            j + 1
        ))
    })?;
    Ok(-(hx_inv * hu))
}
