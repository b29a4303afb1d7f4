//! The attitude through a tumble (docs/model.md, "Through θ = ±π/2"): the
//! plant leaves the thesis's Euler chart within the margin of θ = ±π/2 and
//! comes back, and its flight is the same as an independent integration of
//! the rotation matrix; away from the singularity nothing changes.

use multirotor_model::{
    chart::{euler_turn_within, AttitudeChart, COS_ENTER, MAX_EULER_TURN},
    scenario::{stabilizer_for, StabilizerConfig},
    Allocator, Dynamics, FaultSet, FlightState, Frame, FrameKind, MotorVector, Plant, State,
};
use nalgebra::{Matrix3, Vector3};

/// An independent integration of the same rigid body: the rotation matrix R
/// (body → inertial) and the body rates under `Ṙ = R [Ω]×`,
/// `Î Ω̇ = τ − Ω × ÎΩ`, `r̈ = −g e3 + R F/m`, RK4 on the 18 numbers, R
/// re-orthonormalized after each step. Forces and torques: motors, and the
/// frame's drag of the body airspeed.
struct MatrixBody {
    r_mat: Matrix3<f64>,
    omega: Vector3<f64>,
    pos: Vector3<f64>,
    vel: Vector3<f64>,
}

type Deriv = (Matrix3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>);

fn deriv(d: &Dynamics, b: &MatrixBody, u: &MotorVector) -> Deriv {
    let inertia = d.frame().inertia();
    let p = d.frame().params();
    let mut tau = d.s_rot() * u;
    let mut force = Vector3::new(0.0, 0.0, d.thrust_row().dot(u));
    if let Some(drag) = d.drag() {
        let w = drag.wrench(&(b.r_mat.transpose() * b.vel), &b.omega, &d.rotor_rad_s(u));
        tau += w.torque;
        force += w.force;
    }
    let omega_dot = (tau - b.omega.cross(&inertia.component_mul(&b.omega))).component_div(&inertia);
    (
        b.r_mat * b.omega.cross_matrix(),
        omega_dot,
        b.vel,
        b.r_mat * force / p.mass - Vector3::new(0.0, 0.0, p.g),
    )
}

fn advance(b: &MatrixBody, k: &Deriv, h: f64) -> MatrixBody {
    MatrixBody {
        r_mat: b.r_mat + k.0 * h,
        omega: b.omega + k.1 * h,
        pos: b.pos + k.2 * h,
        vel: b.vel + k.3 * h,
    }
}

fn rk4(d: &Dynamics, b: &MatrixBody, u: &MotorVector, h: f64) -> MatrixBody {
    let k1 = deriv(d, b, u);
    let k2 = deriv(d, &advance(b, &k1, 0.5 * h), u);
    let k3 = deriv(d, &advance(b, &k2, 0.5 * h), u);
    let k4 = deriv(d, &advance(b, &k3, h), u);
    let sum = (
        k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0,
        k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1,
        k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2,
        k1.3 + k2.3 * 2.0 + k3.3 * 2.0 + k4.3,
    );
    let mut next = advance(b, &sum, h / 6.0);
    // nearest rotation (polar decomposition by SVD)
    let svd = next.r_mat.svd(true, true);
    next.r_mat = svd.u.unwrap() * svd.v_t.unwrap();
    next
}

/// Fly a plant and the matrix body side by side from rest at θ = 0 with body
/// rates `omega0` and constant inputs `u`; returns the largest differences in
/// attitude (‖ΔR‖), body rates and position, the charts visited, and the
/// largest θ.
fn side_by_side(
    frame: Frame,
    omega0: [f64; 3],
    u: MotorVector,
    t_end: f64,
    h: f64,
) -> (f64, f64, f64, Vec<AttitudeChart>, f64, Plant) {
    let kind = frame.kind();
    let d = Dynamics::new(frame, FaultSet::none(kind)).unwrap();
    let u = d.motor_inputs(&u);
    let mut plant = Plant::from_body(
        d.clone(),
        [1.0, 0.0, 0.0, 0.0],
        omega0,
        [0.0, 0.0, 100.0],
        [0.0; 3],
        u,
    )
    .unwrap();
    let mut body = MatrixBody {
        r_mat: Matrix3::identity(),
        omega: Vector3::from(omega0),
        pos: Vector3::new(0.0, 0.0, 100.0),
        vel: Vector3::zeros(),
    };
    let (mut dr, mut dw, mut dp) = (0.0f64, 0.0f64, 0.0f64);
    let mut charts = vec![plant.attitude_chart()];
    let mut max_theta: f64 = 0.0;
    for _ in 0..(t_end / h).round() as usize {
        plant.step(h, &u).unwrap();
        body = rk4(&d, &body, &u, h);
        if charts.last() != Some(&plant.attitude_chart()) {
            charts.push(plant.attitude_chart());
        }
        let s = plant.state();
        assert!(s.x.iter().chain(&s.xdot).all(|v| v.is_finite()), "{s:?}");
        max_theta = max_theta.max(s.x[1].abs());
        dr = dr.max((plant.rotation() - body.r_mat).norm());
        // and the Euler view is the same rotation
        let b = multirotor_model::kinematics::b_matrix(&Vector3::from(s.x));
        dr = dr.max((b - body.r_mat).norm());
        dw = dw.max((Vector3::from(plant.body_rates()) - body.omega).norm());
        dp = dp.max((Vector3::from(s.r) - body.pos).norm());
    }
    (dr, dw, dp, charts, max_theta, plant)
}

/// Torque-free: the free body tumbles over θ = π/2 and back; the plant
/// switches to the quaternion chart and back, matches the matrix body, and
/// conserves kinetic energy and inertial angular momentum.
#[test]
fn a_free_tumble_through_theta_pi_2_matches_an_independent_integration() {
    let mut p = Frame::thesis(FrameKind::Quad).params().to_owned();
    p.g = 0.0;
    let frame = Frame::with_params(FrameKind::Quad, p).unwrap();
    let inertia = frame.inertia();
    // a pitch tumble (about the axis of least inertia) with a wobble, its
    // angular momentum horizontal so that the nose passes the vertical
    let omega0 = [0.1, 2.0, 0.0];
    let (dr, dw, dp, charts, max_theta, plant) =
        side_by_side(frame, omega0, MotorVector::zeros(), 6.0, 2.5e-4);
    println!("free tumble: ‖ΔR‖ {dr:.2e}, ΔΩ {dw:.2e}, Δr {dp:.2e}, charts {charts:?}, max θ {max_theta:.6}");
    assert!(max_theta > 1.5, "never came near θ = π/2: {max_theta}");
    assert!(
        charts.len() >= 3 && charts.contains(&AttitudeChart::Quaternion),
        "{charts:?}"
    );
    assert!(dr < 1e-9 && dw < 1e-9 && dp < 1e-9, "{dr} {dw} {dp}");
    // invariants of the free body
    let w0 = Vector3::from(omega0);
    let w = Vector3::from(plant.body_rates());
    let e0 = 0.5 * w0.dot(&inertia.component_mul(&w0));
    let e = 0.5 * w.dot(&inertia.component_mul(&w));
    let h0 = inertia.component_mul(&w0);
    let h = plant.rotation() * inertia.component_mul(&w);
    println!(
        "energy drift {:.2e}, momentum drift {:.2e}",
        (e - e0).abs() / e0,
        (h - h0).norm() / h0.norm()
    );
    assert!((e - e0).abs() < 1e-10 * e0, "{e} vs {e0}");
    assert!((h - h0).norm() < 1e-10 * h0.norm(), "{h} vs {h0}");
}

/// Under thrust, gravity and drag, pitching over: position and attitude as
/// the matrix body's.
#[test]
fn a_powered_flip_with_drag_matches_an_independent_integration() {
    let frame = Frame::physical(FrameKind::Quad)
        .with_motor_time_constant(0.0)
        .unwrap();
    let hover = frame.hover_u();
    // motors 1 and 3 unequal: a pitch torque that flips the quad over
    let u = MotorVector::from_fn(|j, _| match j {
        0 => 1.3 * hover,
        2 => 0.7 * hover,
        1 | 3 => hover,
        _ => 0.0,
    });
    let (dr, dw, dp, charts, max_theta, _) = side_by_side(frame, [0.0; 3], u, 2.0, 5e-4);
    println!("powered flip: ‖ΔR‖ {dr:.2e}, ΔΩ {dw:.2e}, Δr {dp:.2e}, charts {charts:?}");
    assert!(
        max_theta > 1.5 && charts.contains(&AttitudeChart::Quaternion),
        "{charts:?}"
    );
    assert!(dr < 1e-8 && dw < 1e-7 && dp < 1e-7, "{dr} {dw} {dp}");
}

/// Away from the singularity the chart changes nothing: the chapter 6 run
/// (hexa, motor 1 failed, the thesis's model without drag, 1° off) and a
/// tumble with |θ| < 0.5 give the same states with chart switching on and off.
#[test]
fn away_from_the_singularity_results_are_those_of_the_euler_chart() {
    let kind = FrameKind::Hexa;
    let frame = Frame::thesis(kind);
    let faults = FaultSet::new(kind, &[1]).unwrap();
    let a = Allocator::new(frame.clone(), faults)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    let d = Dynamics::new(frame, faults).unwrap();
    let law = stabilizer_for(&d, &a, &StabilizerConfig::default()).unwrap();
    let s0 = State::at_rest(
        [0.0, 1f64.to_radians(), -1f64.to_radians()],
        [0.0, 0.0, 3.0],
    );
    let u0 = a.u.unwrap();
    let mut on = Plant::new(d.clone(), s0, u0).unwrap();
    let mut off = Plant::new(d, s0, u0).unwrap().with_chart_switching(false);
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        let c1 = law.command(on.state_vector(), 3.0, 0.0);
        let c2 = law.command(off.state_vector(), 3.0, 0.0);
        on.step(2e-4, &c1.u).unwrap();
        off.step(2e-4, &c2.u).unwrap();
        worst = worst.max((on.state_vector() - off.state_vector()).amax());
        assert_eq!(on.attitude_chart(), AttitudeChart::Euler);
    }
    assert!(worst <= 1e-12, "{worst}");

    let mut p = Frame::thesis(FrameKind::Octo).params().to_owned();
    p.g = 0.0;
    let frame = Frame::with_params(FrameKind::Octo, p).unwrap();
    let d = Dynamics::new(frame, FaultSet::none(FrameKind::Octo)).unwrap();
    let s0 = State {
        x: [0.1, 0.05, -0.08],
        xdot: [6.0, 0.4, -0.3],
        r: [0.0; 3],
        rdot: [0.0; 3],
    };
    let mut on = Plant::new(d.clone(), s0, MotorVector::zeros()).unwrap();
    let mut off = Plant::new(d, s0, MotorVector::zeros())
        .unwrap()
        .with_chart_switching(false);
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        on.step(5e-4, &MotorVector::zeros()).unwrap();
        off.step(5e-4, &MotorVector::zeros()).unwrap();
        worst = worst.max((on.state_vector() - off.state_vector()).amax());
        assert!(on.state().x[1].cos() > COS_ENTER);
    }
    assert!(worst <= 1e-12, "{worst}");
}

/// Any angles are an attitude: θ beyond π/2 is the same rotation in the chart
/// that describes it, and upside down (φ = π) stays in the Euler chart.
#[test]
fn any_initial_angles_are_taken() {
    let d = Dynamics::new(
        Frame::thesis(FrameKind::Hexa),
        FaultSet::none(FrameKind::Hexa),
    )
    .unwrap();
    for x in [
        [0.3, 2.5, -0.4],
        [0.0, std::f64::consts::FRAC_PI_2, 0.0],
        [1.0, 0.2, std::f64::consts::PI],
        [0.0, -3.0, 7.0],
    ] {
        let p = Plant::new(
            d.clone(),
            State::at_rest(x, [0.0, 0.0, 10.0]),
            MotorVector::zeros(),
        )
        .unwrap();
        let b = multirotor_model::kinematics::b_matrix(&Vector3::from(x));
        assert!((p.rotation() - b).norm() < 1e-12, "{x:?}");
        let th = p.state().x[1];
        assert!(th.abs() <= std::f64::consts::FRAC_PI_2, "{x:?}: {th}");
        assert_eq!(
            p.attitude_chart() == AttitudeChart::Quaternion,
            th.cos() <= 0.2 + 1e-12,
            "{x:?}"
        );
    }
}

/// A fast tumble at the detection sweep's step (h = 1 ms): at |Ω| ≈ 66 rad/s
/// one Euler-chart step turns ψ, φ by |Ω| h / cos θ, which near the margin
/// approaches 1 and left RK4 off by about 1 rad/s in Ω in one step; with
/// [`MAX_EULER_TURN`] the plant takes such steps in the quaternion chart and
/// stays with the matrix body (ten times finer steps) over 0.5 s of passes
/// through θ = ±π/2.
#[test]
fn a_fast_tumble_at_a_millisecond_step_matches_an_independent_integration() {
    let mut p = Frame::thesis(FrameKind::Octo).params().to_owned();
    p.g = 0.0;
    let frame = Frame::with_params(FrameKind::Octo, p).unwrap();
    let d = Dynamics::new(frame, FaultSet::none(FrameKind::Octo)).unwrap();
    let u = MotorVector::zeros();
    // angular momentum horizontal: the nose passes the vertical every turn
    let omega0 = [3.0, 66.0, 0.0];
    let mut plant = Plant::from_body(
        d.clone(),
        [1.0, 0.0, 0.0, 0.0],
        omega0,
        [0.0; 3],
        [0.0; 3],
        u,
    )
    .unwrap();
    let mut body = MatrixBody {
        r_mat: Matrix3::identity(),
        omega: Vector3::from(omega0),
        pos: Vector3::zeros(),
        vel: Vector3::zeros(),
    };
    let (mut dw, mut step_dw, mut max_theta, mut quaternion) = (0.0f64, 0.0f64, 0.0f64, false);
    for _ in 0..500 {
        let before = Vector3::from(plant.body_rates()) - body.omega;
        plant.step(1e-3, &u).unwrap();
        for _ in 0..10 {
            body = rk4(&d, &body, &u, 1e-4);
        }
        let after = Vector3::from(plant.body_rates()) - body.omega;
        dw = dw.max(after.norm());
        step_dw = step_dw.max((after - before).norm());
        max_theta = max_theta.max(plant.state().x[1].abs());
        quaternion |= plant.attitude_chart() == AttitudeChart::Quaternion;
    }
    println!("fast tumble: ΔΩ {dw:.2e}, largest in one step {step_dw:.2e}, max θ {max_theta:.4}");
    assert!(max_theta > 1.5 && quaternion, "{max_theta}");
    assert!(step_dw < 2e-3 && dw < 2e-2, "{step_dw} {dw}");
    // the bound itself: far from it at hover rates, crossed by this tumble
    assert!(euler_turn_within(1.0, 1.0, 1e-3, 1.0));
    assert!(!euler_turn_within(0.3, 66.0, 1e-3, 1.0) && MAX_EULER_TURN <= 0.2);
}
