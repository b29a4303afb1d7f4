//! Theorem 3, (4.12): the printed affine estimate of x(u) for the quad at
//! x̃ = (0, 0.5236, 0), ũ = (5118.6279, 5117.6279, 5117.6279, 5118.6279) rpm.
//! The printed matrix is H_x⁻¹ H_u with the rows ε1 (yaw) and e2 of (4.7).

#![allow(clippy::approx_constant)] // 0.5236 is the printed x̃ of (4.12), not π/6

use multirotor_model::sensitivity::attitude_sensitivity;
use multirotor_model::{FaultSet, Frame, FrameKind, ModelError, MotorVector};

fn u_tilde() -> MotorVector {
    let w = [5118.6279, 5117.6279, 5117.6279, 5118.6279];
    MotorVector::from_fn(|j, _| if j < 4 { w[j] * w[j] } else { 0.0 })
}

#[test]
fn reproduces_4_12() {
    let frame = Frame::thesis(FrameKind::Quad);
    let none = FaultSet::none(FrameKind::Quad);
    let dx_du = attitude_sensitivity(&frame, &none, [0.0, 0.5236, 0.0], &u_tilde(), 0, 1).unwrap();
    let printed = [
        [-0.7946e-5, 0.7946e-5, -0.7946e-5, 0.7946e-5],
        [-0.1653e-7, -0.1653e-7, -0.1653e-7, -0.1653e-7],
        [-0.3973e-5, 0.3973e-5, -0.3973e-5, 0.3973e-5],
    ];
    for r in 0..3 {
        for c in 0..4 {
            let got = -dx_du[(r, c)];
            let want: f64 = printed[r][c];
            // four printed digits: within half a unit of the last one
            let half_unit = 0.5 * 10f64.powf(want.abs().log10().floor() - 3.0);
            assert!(
                (got - want).abs() <= half_unit,
                "[{r},{c}] {got:e} vs printed {want:e}"
            );
        }
    }
}

#[test]
fn singular_choice_of_rows_is_an_error() {
    let frame = Frame::thesis(FrameKind::Quad);
    let none = FaultSet::none(FrameKind::Quad);
    let r = attitude_sensitivity(&frame, &none, [0.0, 0.5236, 0.0], &u_tilde(), 1, 0);
    assert!(matches!(r, Err(ModelError::Singular(_))));
}
