//! Every number the thesis prints for chapters 4–6 (the table in docs/model.md),
//! through the public API, to 1e-6 relative.

use multirotor_model::{Allocator, FaultSet, FaultType, FlightState, Frame, FrameKind};

fn solve(kind: FrameKind, failed: &[u32], fs: FlightState) -> multirotor_model::Allocation {
    let a = Allocator::new(Frame::thesis(kind), FaultSet::new(kind, failed).unwrap()).unwrap();
    a.solve(&fs).unwrap()
}

fn close(got: f64, want: f64) {
    let rel = (got - want).abs() / want.abs().max(1e-12);
    assert!(
        rel < 1e-6,
        "got {got}, printed {want} (relative error {rel:e})"
    );
}

/// A number printed with fewer digits than 1e-6 relative: agree to half a unit of its last digit.
fn close_printed(got: f64, printed: f64, decimals: i32) {
    let half_ulp = 0.5 * 10f64.powi(-decimals);
    assert!(
        (got - printed).abs() <= half_ulp,
        "got {got}, printed {printed} ({decimals} decimals)"
    );
}

fn check_rpm(a: &multirotor_model::Allocation, want: &[f64]) {
    let rpm = a.rpm();
    assert_eq!(rpm.len(), want.len());
    for (j, (g, w)) in rpm.iter().zip(want).enumerate() {
        if *w == 0.0 {
            assert!(g.abs() < 1e-3, "motor {}: got {g}, printed 0", j + 1);
        } else {
            close(*g, *w);
        }
    }
}

fn deg(d: f64) -> f64 {
    d.to_radians()
}

#[test]
fn a_quad_hover() {
    let a = solve(FrameKind::Quad, &[], FlightState::hover());
    assert_eq!(a.fault_type, FaultType::TypeI);
    check_rpm(&a, &[4762.4891; 4]);
}

#[test]
fn b_quad_yaw() {
    let a = solve(
        FrameKind::Quad,
        &[],
        FlightState {
            psi_ddot: 2.0,
            ..Default::default()
        },
    );
    check_rpm(&a, &[4359.3992, 5134.0279, 4359.3992, 5134.0279]);
    close(a.psi_ddot, 2.0);
}

#[test]
fn c_quad_pitch() {
    let a = solve(
        FrameKind::Quad,
        &[],
        FlightState {
            theta: deg(30.0),
            ..Default::default()
        },
    );
    check_rpm(&a, &[5117.6279; 4]);
}

#[test]
fn d_quad_roll() {
    let a = solve(
        FrameKind::Quad,
        &[],
        FlightState {
            phi: deg(20.0),
            ..Default::default()
        },
    );
    check_rpm(&a, &[4912.9359; 4]);
}

#[test]
fn e_f_quad_climb_descend() {
    check_rpm(
        &solve(
            FrameKind::Quad,
            &[],
            FlightState {
                c: 3.0,
                ..Default::default()
            },
        ),
        &[5442.4121; 4],
    );
    check_rpm(
        &solve(
            FrameKind::Quad,
            &[],
            FlightState {
                c: -0.1,
                ..Default::default()
            },
        ),
        &[4738.1449; 4],
    );
}

#[test]
fn g_hexa_yaw() {
    let a = solve(
        FrameKind::Hexa,
        &[],
        FlightState {
            psi_ddot: 1.0,
            ..Default::default()
        },
    );
    check_rpm(
        &a,
        &[
            3570.2251, 4483.3457, 4483.3457, 4052.5853, 4052.5853, 4876.2003,
        ],
    );
}

#[test]
fn h_hexa_pitch() {
    let a = solve(
        FrameKind::Hexa,
        &[],
        FlightState {
            theta: deg(1.0),
            ..Default::default()
        },
    );
    check_rpm(&a, &[4273.7220; 6]);
}

#[test]
fn j_octo_pitch() {
    let a = solve(
        FrameKind::Octo,
        &[],
        FlightState {
            theta: 0.01745,
            ..Default::default()
        },
    );
    check_rpm(&a, &[4896.1635; 8]);
}

#[test]
fn capital_a_hexa_motor_3_failed() {
    let a = solve(FrameKind::Hexa, &[3], FlightState::hover());
    assert_eq!(a.fault_type, FaultType::TypeI);
    check_rpm(
        &a,
        &[5233.820507, 5233.820507, 0.0, 5233.820507, 5233.820507, 0.0],
    );
}

#[test]
fn capital_c_quad_motor_2_failed_type_ii() {
    let a = solve(FrameKind::Quad, &[2], FlightState::hover());
    assert_eq!(a.fault_type, FaultType::TypeII);
    check_rpm(&a, &[6735.1766, 0.0, 6735.1766, 0.0]);
    close_printed(a.psi_ddot, -12.3371, 4);
}

#[test]
fn capital_d_quad_motors_1_3_failed_line_case() {
    let a = solve(
        FrameKind::Quad,
        &[1, 3],
        FlightState {
            phi_ddot: 17.4533,
            ..Default::default()
        },
    );
    assert!(a.is_line_case());
    assert_eq!(a.fault_type, FaultType::TypeII);
    check_rpm(&a, &[0.0, 6535.6936, 0.0, 6928.9189]);
    close_printed(a.psi_ddot, 12.3371, 4);
}

#[test]
fn chapter_6_hexa_motor_1_failed() {
    let a = solve(FrameKind::Hexa, &[1], FlightState::hover());
    assert_eq!(a.fault_type, FaultType::TypeI);
    check_rpm(&a, &[0.0, 5233.8205, 5233.8205, 0.0, 5233.8205, 5233.8205]);
}
