//! A described vehicle's plant against an independent rigid-body
//! integration of the same rotors: the rotation matrix and body rates under
//! `Ṙ = R [Ω]×`, `Î Ω̇ = τ − Ω × ÎΩ`, `r̈ = −g e3 + R F/m`, with the force
//! and torque summed rotor by rotor from the vehicle file's positions, axes,
//! directions, k_f and k_m (never from `S_rot`, `S_tra`).

use multirotor_model::{
    vehicle::{self, VehicleSpec},
    Dynamics, FaultSet, Frame, MotorVector, Plant,
};
use nalgebra::{Matrix3, Vector3};

struct Body {
    r: Matrix3<f64>,
    w: Vector3<f64>,
    p: Vector3<f64>,
    v: Vector3<f64>,
}

type D = (Matrix3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>);

fn deriv(spec: &VehicleSpec, b: &Body, u: &[f64]) -> D {
    let (mut f, mut tau) = (Vector3::zeros(), Vector3::zeros());
    for (rotor, &uj) in spec.rotors.iter().zip(u) {
        let a = Vector3::from(rotor.axis).normalize();
        let fj = a * rotor.k_f * uj;
        f += fj;
        // the rotor's drag moment opposes its spin: a P (ccw) rotor turns the body cw about a
        let spin = if rotor.p { -1.0 } else { 1.0 };
        tau += Vector3::from(rotor.position).cross(&fj) + a * spin * rotor.k_m * uj;
    }
    let i = Vector3::from(spec.inertia);
    let wd = (tau - b.w.cross(&i.component_mul(&b.w))).component_div(&i);
    (
        b.r * b.w.cross_matrix(),
        wd,
        b.v,
        b.r * f / spec.mass - Vector3::new(0.0, 0.0, spec.g),
    )
}

fn add(b: &Body, k: &D, h: f64) -> Body {
    Body {
        r: b.r + k.0 * h,
        w: b.w + k.1 * h,
        p: b.p + k.2 * h,
        v: b.v + k.3 * h,
    }
}

fn rk4(spec: &VehicleSpec, b: &Body, u: &[f64], h: f64) -> Body {
    let k1 = deriv(spec, b, u);
    let k2 = deriv(spec, &add(b, &k1, 0.5 * h), u);
    let k3 = deriv(spec, &add(b, &k2, 0.5 * h), u);
    let k4 = deriv(spec, &add(b, &k3, h), u);
    let s = (
        k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0,
        k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1,
        k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2,
        k1.3 + k2.3 * 2.0 + k3.3 * 2.0 + k4.3,
    );
    let mut n = add(b, &s, h / 6.0);
    let svd = n.r.svd(true, true);
    n.r = svd.u.unwrap() * svd.v_t.unwrap();
    n
}

/// Fly both from a tilted, turning start with unequal constant inputs;
/// the largest differences in attitude, rates and position.
fn compare(text: &str, h: f64) -> (f64, f64, f64) {
    let spec = VehicleSpec::from_yaml(text).unwrap();
    // the thesis's drag-free, lag-free equations: what the rigid body has
    let frame: Frame = vehicle::from_text(text)
        .unwrap()
        .with_drag(None)
        .unwrap()
        .with_motor_time_constant(0.0)
        .unwrap();
    let n = frame.motors();
    let hover = frame.hover_u();
    let u_list: Vec<f64> = (0..n).map(|j| hover * (0.9 + 0.05 * j as f64)).collect();
    let u = MotorVector::from_fn(|j, _| u_list.get(j).copied().unwrap_or(0.0));
    let d = Dynamics::new(
        frame,
        FaultSet::none(multirotor_model::FrameKind::Custom(n as u8)),
    )
    .unwrap();
    let omega0 = [0.3, -0.2, 0.5];
    let mut plant = Plant::from_body(
        d,
        [1.0, 0.0, 0.0, 0.0],
        omega0,
        [0.0, 0.0, 50.0],
        [1.0, 0.0, 0.0],
        u,
    )
    .unwrap();
    let mut b = Body {
        r: Matrix3::identity(),
        w: Vector3::from(omega0),
        p: Vector3::new(0.0, 0.0, 50.0),
        v: Vector3::new(1.0, 0.0, 0.0),
    };
    let (mut dr, mut dw, mut dp) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..(2.0 / h).round() as usize {
        plant.step(h, &u).unwrap();
        b = rk4(&spec, &b, &u_list, h);
        dr = dr.max((plant.rotation() - b.r).norm());
        dw = dw.max((Vector3::from(plant.body_rates()) - b.w).norm());
        dp = dp.max((Vector3::from(plant.state().r) - b.p).norm());
    }
    (dr, dw, dp)
}

#[test]
fn the_x500_plant_is_the_rigid_body_of_its_rotors() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../vehicles/x500.yaml"
    ))
    .unwrap();
    let (dr, dw, dp) = compare(&text, 1e-3);
    println!("x500: ‖ΔR‖ {dr:.2e}, ΔΩ {dw:.2e}, Δr {dp:.2e}");
    assert!(dr < 1e-8 && dw < 1e-7 && dp < 1e-7, "{dr} {dw} {dp}");
}

#[test]
fn a_tilted_coaxial_vehicle_is_the_rigid_body_of_its_rotors() {
    // a coaxial Y6 whose lower rotors lean out 10° and sit 5 cm below: lateral
    // thrust and r × F with z offsets, which the thesis's frames never have
    let (s, c) = (0.17365, 0.98481);
    let text = format!(
        "name: tilted_y6
mass: 2.3
inertia: [0.0265, 0.0262, 0.047]
k_f: 9.37e-8
k_m: 1.5e-9
u_max: 9.1e7
rotors:
  - {{position: [0.123, -0.213, 0.05], direction: P}}
  - {{position: [0.123, 0.213, 0.05], direction: N}}
  - {{position: [-0.246, 0.0, 0.05], direction: P}}
  - {{position: [0.123, -0.213, -0.05], axis: [{a}, {b}, {c}], direction: N}}
  - {{position: [0.123, 0.213, -0.05], axis: [{a}, {d}, {c}], direction: P}}
  - {{position: [-0.246, 0.0, -0.05], axis: [-{s}, 0.0, {c}], direction: N}}
",
        a = 0.5 * s,
        b = -0.866 * s,
        d = 0.866 * s,
    );
    // the two RK4 schemes differ by their truncation errors, O(h⁴): halving
    // the step takes the difference down ~16× (a wrong force or torque would not)
    let (dr, dw, dp) = compare(&text, 1e-3);
    let (dr2, dw2, dp2) = compare(&text, 5e-4);
    println!(
        "tilted Y6: ‖ΔR‖ {dr:.2e} → {dr2:.2e}, ΔΩ {dw:.2e} → {dw2:.2e}, Δr {dp:.2e} → {dp2:.2e}"
    );
    assert!(dr < 1e-7 && dw < 1e-6 && dp < 1e-7, "{dr} {dw} {dp}");
    assert!(
        dr2 < dr / 8.0 && dw2 < dw / 8.0 && dp2 < dp / 8.0,
        "{dr2} {dw2} {dp2}"
    );
}
