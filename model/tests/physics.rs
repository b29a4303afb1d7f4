//! Physics beyond the thesis: rotor and body drag ([`multirotor_model::aero`]),
//! the steady type II spin ψ̇* and its stabilization, the ground, and fault
//! sets beyond the thesis's n ≤ 2p − 2. Every one of these is switched off in
//! the thesis's model (`Frame::thesis`, `Scenario::ground = None`).

use multirotor_model::aero::RPM_TO_RAD_S;
use multirotor_model::dynamics::Wrench;
use multirotor_model::scenario::{run, Scenario, StabilizerConfig};
use multirotor_model::{
    Allocator, Dynamics, FaultSet, FaultType, FlightState, Frame, FrameKind, Ground, MotorVector,
    Plant, RotorDrag, State,
};
use proptest::prelude::*;

fn kind_strategy() -> impl Strategy<Value = FrameKind> {
    prop_oneof![
        Just(FrameKind::Quad),
        Just(FrameKind::Hexa),
        Just(FrameKind::Octo)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    /// The drag wrench's power in the air's frame, F·v_b + τ·Ω, is never
    /// positive: drag only takes energy, whatever the state, wind and inputs.
    #[test]
    fn drag_never_does_positive_work(
        kind in kind_strategy(),
        x in prop::array::uniform3(-1.2f64..1.2),
        xdot in prop::array::uniform3(-20.0f64..20.0),
        rdot in prop::array::uniform3(-15.0f64..15.0),
        wind in prop::array::uniform3(-10.0f64..10.0),
        u in prop::array::uniform12(0.0f64..1.0e8),
        factor in 0.1f64..10.0,
    ) {
        let frame = Frame::physical(kind)
            .with_drag(Some(RotorDrag::thesis_scaled().times(factor)))
            .unwrap();
        let mut d = Dynamics::new(frame, FaultSet::none(kind)).unwrap();
        d.set_wind(wind).unwrap();
        let s = State { x, xdot, r: [0.0, 0.0, 3.0], rdot }.to_vector();
        let u = MotorVector::from(u);
        let w = d.aero_wrench(&s, &u).unwrap();
        let (v_b, omega) = d.body_airspeed_and_rates(&s);
        let p = w.power(&v_b, &omega);
        let scale = (w.force.norm() * v_b.norm() + w.torque.norm() * omega.norm()).max(1e-300);
        prop_assert!(p <= 1e-12 * scale, "power {p} W > 0 at {s:?}");
    }

    /// With drag off the physical frame's right-hand side is the thesis's,
    /// bit for bit: the drag-free invariants (Z, Y independent of ψ, energy and
    /// momentum conservation, the printed numbers) still hold.
    #[test]
    fn drag_off_is_the_thesis_model(
        kind in kind_strategy(),
        x in prop::array::uniform3(-1.2f64..1.2),
        xdot in prop::array::uniform3(-20.0f64..20.0),
        rdot in prop::array::uniform3(-15.0f64..15.0),
        u in prop::array::uniform12(0.0f64..1.0e8),
    ) {
        let off = Frame::physical(kind).with_drag(None).unwrap();
        let thesis = Frame::thesis(kind);
        let d_off = Dynamics::new(off, FaultSet::none(kind)).unwrap();
        let d_th = Dynamics::new(thesis, FaultSet::none(kind)).unwrap();
        let s = State { x, xdot, r: [0.0, 0.0, 3.0], rdot }.to_vector();
        let u = d_th.motor_inputs(&MotorVector::from(u));
        prop_assert_eq!(d_off.rhs(&s, &u, &Wrench::default()), d_th.rhs(&s, &u, &Wrench::default()));
        prop_assert!(d_off.aero_wrench(&s, &u).is_none());
    }
}

/// The type II spin settles where the drag's yaw damping γ = k_d Σ ω_i ℓ²
/// balances the remaining yaw torque τ_z: ψ̇* = τ_z / γ, computed here from
/// the coefficients alone and compared with the allocator's root of ψ̈(ψ̇) = 0.
#[test]
fn psi_dot_equilibrium_balances_yaw_torque_and_drag() {
    let frame = Frame::physical(FrameKind::Quad);
    let faults = FaultSet::new(FrameKind::Quad, &[2]).unwrap();
    let a = Allocator::new(frame.clone(), faults)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    assert_eq!(a.fault_type, FaultType::TypeII);
    // ψ̈ stays the thesis's value at ψ̇ = 0
    assert!((a.psi_ddot + 12.3371).abs() < 5e-5, "{}", a.psi_ddot);
    let u = a.u.unwrap();
    let p = frame.params();
    let tau_z: f64 = (0..4)
        .map(|j| if j % 2 == 0 { -p.k_m } else { p.k_m } * u[j])
        .sum();
    let drag = p.drag.unwrap();
    let gamma: f64 = (0..4)
        .map(|j| drag.k_d * u[j].sqrt() * RPM_TO_RAD_S * p.arm * p.arm)
        .sum();
    let expected = tau_z / gamma;
    let got = a.psi_dot_equilibrium.unwrap();
    assert!(
        (got - expected).abs() < 1e-9 * expected.abs(),
        "{got} vs {expected}"
    );
    // the documented figures: about −7.93 rad/s, time constant I33/γ ≈ 0.64 s
    assert!((got + 7.9333).abs() < 1e-3, "{got}");
    assert!((p.inertia[2] / gamma - 0.644).abs() < 0.005);
    // without drag there is no steady spin
    let thesis = Allocator::new(Frame::thesis(FrameKind::Quad), faults)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    assert_eq!(thesis.psi_dot_equilibrium, Some(0.0));
    assert!(!thesis.spin_settles() && a.spin_settles());
}

fn spinning_run(failed: &[u32], offset: [f64; 3], duration: f64) -> (f64, f64, f64) {
    let frame = Frame::physical(FrameKind::Quad);
    let faults = FaultSet::new(FrameKind::Quad, failed).unwrap();
    let mut sc = Scenario::new(frame, faults);
    sc.duration = duration;
    sc.step = 1e-3;
    sc.initial_offset = offset;
    sc.stabilizer = Some(StabilizerConfig::default());
    let r = run(&sc, |_| {}).unwrap();
    assert!(r.stabilizer_error.is_none(), "{:?}", r.stabilizer_error);
    let s = r.final_state;
    let tilt = (s.x[1].cos() * s.x[2].cos()).clamp(-1.0, 1.0).acos();
    let psi_star = r.allocation.psi_dot_equilibrium.unwrap();
    (s.xdot[0], psi_star, tilt.max((s.r[2] - 3.0).abs()))
}

/// Quad, motor 2 failed (type II), stabilized at its spinning operating point
/// from a 0.02 rad pitch: after 30 s the spin is at ψ̇* (not accelerating)
/// and the tilt and altitude error are gone. Drag and a 30 ms motor lag on.
#[test]
fn quad_motor_2_settles_at_its_spin_and_holds_tilt() {
    let (psi_dot, psi_star, err) = spinning_run(&[2], [0.0, 0.02, 0.0], 30.0);
    assert!(
        (psi_dot - psi_star).abs() < 0.02 * psi_star.abs(),
        "ψ̇ = {psi_dot} vs ψ̇* = {psi_star}"
    );
    assert!(err < 1e-3, "tilt/altitude error {err}");
}

/// Quad with two opposite motors failed (case (D), the survivors co-rotate):
/// the spinning bicopter. A 0.01 rad tilt of either sign in either axis is
/// taken back below 1e-3 rad within 10 s — pitch too, which the motors do
/// not torque: the spin's gyroscopic coupling reaches it.
#[test]
fn spinning_bicopter_takes_back_a_tilt_in_either_axis() {
    for failed in [[1u32, 3], [2, 4]] {
        for offset in [
            [0.0, 0.01, 0.0],
            [0.0, -0.01, 0.0],
            [0.0, 0.0, 0.01],
            [0.0, 0.0, -0.01],
        ] {
            let (psi_dot, psi_star, err) = spinning_run(&failed, offset, 10.0);
            assert!(
                err < 1e-3,
                "{failed:?} {offset:?}: tilt/altitude error {err}"
            );
            assert!((psi_dot - psi_star).abs() < 0.05 * psi_star.abs());
        }
    }
}

/// An infeasible fault set falls onto the ground and stays there: never below
/// it, no NaN, the impact speed reported (about √(2 g · 3 m) less the body drag).
#[test]
fn infeasible_vehicle_ends_on_the_ground_with_its_impact_speed() {
    for (kind, failed, drag) in [
        (FrameKind::Quad, vec![1, 2], true),
        (FrameKind::Quad, vec![1, 2], false),
        (FrameKind::Quad, vec![1, 2, 3, 4], true),
    ] {
        let frame = if drag {
            Frame::physical(kind)
        } else {
            Frame::thesis(kind)
        };
        let faults = FaultSet::from_list(kind, &failed).unwrap();
        let mut sc = Scenario::new(frame, faults);
        sc.duration = 3.0;
        sc.step = 1e-3;
        let mut lowest = f64::INFINITY;
        let r = run(&sc, |s| lowest = lowest.min(s.plant.state().r[2])).unwrap();
        assert_eq!(r.allocation.fault_type, FaultType::Infeasible);
        assert!(lowest >= 0.0, "{failed:?}: below the ground at {lowest}");
        assert!(r.on_ground);
        let td = r.touchdown.expect("a touchdown");
        let free_fall = (2.0 * 9.80665 * 3.0f64).sqrt();
        assert!(td.impact_speed <= free_fall + 1e-2 && td.impact_speed > 0.9 * free_fall);
        if drag {
            assert!(
                td.impact_speed < free_fall - 0.1,
                "body drag slows the fall"
            );
        } else {
            assert!(
                (td.impact_speed - free_fall).abs() < 1e-2,
                "{}",
                td.impact_speed
            );
        }
        assert!(r.final_state.to_vector().iter().all(|v| v.is_finite()));
        assert_eq!(r.final_state.rdot, [0.0; 3]);
    }
}

/// Resting on the ground with thrust below the weight the vehicle stays (and
/// friction stops it sliding); with thrust above it lifts off at once.
#[test]
fn ground_contact_holds_below_weight_and_releases_above() {
    let kind = FrameKind::Quad;
    let frame = Frame::physical(kind);
    let d = Dynamics::new(frame.clone(), FaultSet::none(kind)).unwrap();
    let hover = frame.hover_u();
    let mut start = State::at_rest([0.0; 3], [0.0, 0.0, 0.0]);
    start.rdot = [1.0, 0.0, 0.0];
    let below = MotorVector::from_fn(|j, _| if j < 4 { 0.8 * hover } else { 0.0 });
    let mut p = Plant::new(d.clone(), start, below)
        .unwrap()
        .with_ground(Some(Ground::default()))
        .unwrap();
    for _ in 0..2000 {
        p.step(1e-3, &below).unwrap();
    }
    let s = p.state();
    assert!(p.on_ground());
    assert_eq!(s.r[2], 0.0);
    assert_eq!(s.rdot, [0.0; 3], "friction stopped the slide");
    // μ N / m = 0.5 · 0.2 g ≈ 0.98 m/s²: 1 m/s stops within ~0.51 m (less with body drag)
    assert!(s.r[0] > 0.35 && s.r[0] < 0.52, "{}", s.r[0]);
    let above = MotorVector::from_fn(|j, _| if j < 4 { 1.2 * hover } else { 0.0 });
    for _ in 0..500 {
        p.step(1e-3, &above).unwrap();
    }
    assert!(!p.on_ground());
    assert!(p.state().r[2] > 0.1, "{}", p.state().r[2]);
    // a start below the ground is refused
    assert!(
        Plant::new(d, State::at_rest([0.0; 3], [0.0, 0.0, -1.0]), below)
            .unwrap()
            .with_ground(Some(Ground::default()))
            .is_err()
    );
}

/// A fault set is a fact up to every motor: the failed motors produce nothing
/// and the allocation says infeasible with the reason.
#[test]
fn any_fault_set_of_valid_motors_is_taken() {
    for (kind, failed) in [
        (FrameKind::Hexa, vec![1, 2, 3, 4]),
        (FrameKind::Hexa, vec![1, 2, 3, 4, 5, 6]),
        (FrameKind::Quad, vec![1, 2, 3]),
        (FrameKind::Octo, vec![1, 2, 3, 4, 5, 6, 7]),
    ] {
        let faults = FaultSet::from_list(kind, &failed).unwrap();
        let frame = Frame::physical(kind);
        let a = Allocator::new(frame.clone(), faults)
            .unwrap()
            .solve(&FlightState::hover())
            .unwrap();
        assert_eq!(a.fault_type, FaultType::Infeasible, "{failed:?}");
        assert!(!a.message.is_empty());
        assert!(a.psi_dot_equilibrium_or_zero().is_finite());
        let d = Dynamics::new(frame, faults).unwrap();
        let u = d.motor_inputs(&MotorVector::repeat(5.0e7));
        for &m in &failed {
            assert_eq!(u[m as usize - 1], 0.0);
        }
    }
}

/// Rotor drag on horizontal motion: a hovering vehicle in a steady wind is
/// pushed downwind (the drag acts on the velocity relative to the air), and a
/// moving one is slowed.
#[test]
fn wind_pushes_through_the_same_drag() {
    let kind = FrameKind::Hexa;
    let frame = Frame::physical(kind).with_motor_time_constant(0.0).unwrap();
    let mut d = Dynamics::new(frame.clone(), FaultSet::none(kind)).unwrap();
    let u = MotorVector::from_fn(|j, _| if j < 6 { frame.hover_u() } else { 0.0 });
    let s = State::at_rest([0.0; 3], [0.0, 0.0, 3.0]).to_vector();
    d.set_wind([5.0, 0.0, 0.0]).unwrap();
    let f = d.rhs(&s, &u, &Wrench::default());
    assert!(f[9] > 0.0, "pushed downwind: {}", f[9]);
    d.set_wind([0.0; 3]).unwrap();
    let mut moving = s;
    moving[9] = 5.0;
    let g = d.rhs(&moving, &u, &Wrench::default());
    assert!((g[9] + f[9]).abs() < 1e-12, "same drag, air or body moving");
    // the H-force grows with rotor speed: a linear drag k_d Σ ω_i v
    let w = d.rotor_rad_s(&u);
    let model = d.drag().unwrap();
    let lin: f64 = model.coefficients.k_d * w.iter().sum::<f64>() * 5.0;
    let total = d
        .aero_wrench(&moving, &u)
        .map(|a| -a.force.x)
        .unwrap_or_default();
    let parasitic = 25.0 * model.coefficients.c_d[0];
    assert!(
        (total - lin - parasitic).abs() < 1e-9 * total,
        "{total} vs {lin} + {parasitic}"
    );
}

/// Dryden turbulence about a 5 m/s wind: the stabilized hexa with motor 1
/// failed keeps its attitude, drifts downwind through the drag, and the same
/// seed gives the same flight.
#[test]
fn turbulent_wind_is_reproducible_and_held() {
    let fly = |seed: u64| {
        let kind = FrameKind::Hexa;
        let mut sc = Scenario::new(Frame::physical(kind), FaultSet::new(kind, &[1]).unwrap());
        sc.duration = 5.0;
        sc.step = 1e-3;
        sc.wind = [5.0, 0.0, 0.0];
        sc.turbulence_seed = Some(seed);
        sc.stabilizer = Some(StabilizerConfig::default());
        let mut worst: f64 = 0.0;
        let r = run(&sc, |s| {
            let st = s.plant.state();
            worst = worst.max(st.x[1].abs().max(st.x[2].abs()));
        })
        .unwrap();
        (r.final_state, worst)
    };
    let (a, worst) = fly(3);
    let (b, _) = fly(3);
    let (c, _) = fly(4);
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(worst < 0.05, "tilt {worst}");
    assert!(a.r[0] > 0.5, "pushed downwind: {:?}", a.r);
}

/// The hexa's adjacent pairs cannot hold (no static operating point leaves
/// the two motors beside the gap above u_min, and no relaxed hover exists at
/// this drag: docs/physics.md): a 0.01 rad tilt of either sign, pitch and
/// roll, must end either held (below 1e-3 rad) or on the ground after a gentle
/// landing: touchdown at ≤ 0.5 m/s with a tilt below 0.1 rad.
#[test]
fn hexa_adjacent_pairs_hold_or_land_gently() {
    let kind = FrameKind::Hexa;
    for failed in [[1u32, 2], [2, 3], [3, 4], [4, 5], [5, 6], [1, 6]] {
        for offset in [
            [0.0, 0.01, 0.0],
            [0.0, -0.01, 0.0],
            [0.0, 0.0, 0.01],
            [0.0, 0.0, -0.01],
        ] {
            let mut sc =
                Scenario::new(Frame::physical(kind), FaultSet::new(kind, &failed).unwrap());
            sc.duration = 15.0;
            sc.step = 1e-3;
            sc.initial_offset = offset;
            sc.stabilizer = Some(StabilizerConfig::default());
            let r = run(&sc, |_| {}).unwrap();
            assert!(
                r.cannot_hold,
                "{failed:?}: the stabilizer should say it cannot hold"
            );
            let s = r.final_state;
            let tilt = (s.x[1].cos() * s.x[2].cos()).clamp(-1.0, 1.0).acos();
            let held = !r.on_ground && tilt < 1e-3;
            let landed = r.on_ground
                && r.touchdown
                    .is_some_and(|t| t.impact_speed <= 0.5 && t.tilt < 0.1);
            assert!(
                held || landed,
                "{failed:?} {offset:?}: tilt {tilt}, {:?}",
                r.touchdown
            );
        }
    }
}
