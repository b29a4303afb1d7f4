//! Upset recovery (docs/recovery.md): from any attitude and body rates up to
//! 6 rad/s the stabilized vehicle is back level within 8 s; in the
//! small-disturbance runs the mode never engages and nothing changes.

use multirotor_model::{
    recovery::{fly_upset, Recovery, RecoveryConfig, RecoveryLaw, Transition, Upset},
    scenario::{run, stabilizer_for, Scenario, StabilizerConfig},
    Allocator, Dynamics, FaultSet, FlightState, Frame, FrameKind,
};
use nalgebra::Vector3;
use std::f64::consts::{FRAC_PI_2, PI};

/// The grid: upside down, on the side, 80° pitch and roll, and between.
fn attitudes() -> Vec<(&'static str, [f64; 3])> {
    let d80 = 80f64.to_radians();
    vec![
        ("upside down (φ = π)", [0.0, 0.0, PI]),
        ("upside down (θ = π)", [0.7, PI, 0.0]),
        ("on the side (φ = π/2)", [0.0, 0.0, FRAC_PI_2]),
        ("on the side (θ = π/2)", [0.0, FRAC_PI_2, 0.0]),
        ("80° pitch", [0.0, d80, 0.0]),
        ("80° roll", [0.0, 0.0, -d80]),
        ("135° roll", [0.0, 0.0, 0.75 * PI]),
        ("θ 0.8, φ 2.0", [1.0, 0.8, 2.0]),
        ("θ −1.2, φ −2.5", [-2.0, -1.2, -2.5]),
    ]
}

fn rates() -> Vec<[f64; 3]> {
    vec![
        [0.0; 3],
        [6.0, 0.0, 0.0],
        [0.0, -6.0, 0.0],
        [3.464, 3.464, 3.464],
        [-4.0, 4.0, -2.0],
    ]
}

#[test]
fn every_held_fault_set_recovers_from_the_upset_grid_within_8_s() {
    let cases: &[(FrameKind, &[u32])] = &[
        (FrameKind::Hexa, &[]),
        (FrameKind::Hexa, &[1]),
        (FrameKind::Octo, &[]),
        (FrameKind::Octo, &[2, 5, 8]),
        (FrameKind::Quad, &[]),
    ];
    let mut failures = Vec::new();
    for (kind, failed) in cases {
        let frame = Frame::physical(*kind);
        let faults = FaultSet::new(*kind, failed).unwrap();
        let (mut worst_t, mut worst_loss, mut n) = (0.0f64, 0.0f64, 0);
        for (name, x0) in attitudes() {
            for w in rates() {
                let o = fly_upset(
                    Some(RecoveryConfig::default()),
                    &frame,
                    faults,
                    x0,
                    w,
                    50.0,
                    8.0,
                    1e-3,
                    0.05,
                )
                .unwrap();
                n += 1;
                worst_loss = worst_loss.max(o.altitude_loss);
                match o.level_at {
                    Some(t) if !o.touched_ground && o.recovery_time > 0.0 => {
                        worst_t = worst_t.max(t)
                    }
                    _ => failures.push(format!("{kind} {failed:?} {name} Ω {w:?}: {o:?}")),
                }
            }
        }
        println!(
            "{kind} {failed:?}: {n} upsets, level (tilt < 0.05 rad) by {worst_t:.2} s at the latest, \
             altitude loss at most {worst_loss:.1} m"
        );
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The spinning quad {2} (type II, motor 4 at u_min in hover): a reported
/// row, not a requirement; it must at least never reach the ground from 50 m
/// and come back from 80° of pitch at rest.
#[test]
fn the_spinning_quad_2_is_reported() {
    let frame = Frame::physical(FrameKind::Quad);
    let faults = FaultSet::new(FrameKind::Quad, &[2]).unwrap();
    let mut ok = 0;
    let mut n = 0;
    for (name, x0) in attitudes() {
        for w in rates() {
            let o = fly_upset(
                Some(RecoveryConfig::default()),
                &frame,
                faults,
                x0,
                w,
                50.0,
                8.0,
                1e-3,
                0.05,
            )
            .unwrap();
            n += 1;
            if o.level_at.is_some() {
                ok += 1;
            }
            assert!(!o.touched_ground, "{name} {w:?}: {o:?}");
            println!(
                "quad {{2}} {name} Ω {w:?}: level at {:?} s, final tilt {:.3}, loss {:.1} m, max r {:.1} rad/s",
                o.level_at, o.final_tilt, o.altitude_loss, o.max_yaw_rate
            );
        }
    }
    println!("quad {{2}}: {ok} of {n} back to tilt < 0.05 rad within 8 s");
    assert!(ok * 10 >= n * 9, "{ok} of {n}");
    let o = fly_upset(
        Some(RecoveryConfig::default()),
        &frame,
        faults,
        [0.0, 80f64.to_radians(), 0.0],
        [0.0; 3],
        50.0,
        8.0,
        1e-3,
        0.05,
    )
    .unwrap();
    assert!(o.level_at.is_some(), "{o:?}");
}

/// The chapter 6 run and small offsets on every frame: the recovery never
/// engages and the flights are bit for bit those without it.
#[test]
fn small_disturbances_never_engage_recovery_and_change_nothing() {
    let cases: &[(FrameKind, &[u32], [f64; 3])] = &[
        (FrameKind::Hexa, &[1], [0.00174533, 0.0, 0.0]),
        (FrameKind::Hexa, &[1], [0.0, 0.0174533, -0.0174533]),
        (FrameKind::Hexa, &[], [0.0, 0.1, 0.0]),
        (FrameKind::Quad, &[2], [0.0, 0.02, 0.0]),
        (FrameKind::Octo, &[2, 5, 8], [0.0, 0.0, 0.05]),
        (FrameKind::Hexa, &[1, 2], [0.0, 0.01, 0.0]),
    ];
    for (kind, failed, x0) in cases {
        for frame in [Frame::thesis(*kind), Frame::physical(*kind)] {
            let mut sc = Scenario::new(frame, FaultSet::new(*kind, failed).unwrap());
            sc.initial_offset = *x0;
            sc.duration = 2.0;
            sc.step = 2e-4;
            sc.stabilizer = Some(StabilizerConfig::default());
            let with = run(&sc, |_| {}).unwrap();
            sc.recovery = None;
            let without = run(&sc, |_| {}).unwrap();
            assert_eq!(with.recovery_steps, 0, "{kind} {failed:?} {x0:?}");
            assert_eq!(with.final_state, without.final_state, "{kind} {failed:?}");
            assert_eq!(with.max_attitude_deviation, without.max_attitude_deviation);
        }
    }
    // the mode is really there: the same code from an upset does engage
    let frame = Frame::physical(FrameKind::Hexa);
    let mut sc = Scenario::new(frame, FaultSet::new(FrameKind::Hexa, &[1]).unwrap());
    sc.initial_offset = [0.0, 1.0, 0.0];
    sc.initial_position = [0.0, 0.0, 50.0];
    sc.stabilizer = Some(StabilizerConfig::default());
    assert!(run(&sc, |_| {}).unwrap().recovery_steps > 0);
}

fn hexa_1() -> (Dynamics, multirotor_model::FeedbackLaw) {
    let kind = FrameKind::Hexa;
    let frame = Frame::physical(kind);
    let faults = FaultSet::new(kind, &[1]).unwrap();
    let a = Allocator::new(frame.clone(), faults)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    let d = Dynamics::new(frame, faults).unwrap();
    let law = stabilizer_for(&d, &a, &StabilizerConfig::default()).unwrap();
    (d, law)
}

fn upset(x: [f64; 3], w: [f64; 3]) -> Upset {
    let q = multirotor_model::kinematics::attitude_quaternion(&x);
    Upset::new(q, w, x[0], 50.0, 0.0).unwrap()
}

/// Hysteresis: engaged beyond 0.6 rad or 4 rad/s, handed back only below
/// 0.15 rad and 1 rad/s; at the hand-back the linear law holds the heading found.
#[test]
fn the_mode_switches_with_hysteresis_and_gives_up_the_heading() {
    let (d, mut law) = hexa_1();
    let mut r = Recovery::new(RecoveryLaw::new(&d, &law, RecoveryConfig::default()));
    assert_eq!(
        r.update(0.0, &upset([0.0, 0.5, 0.0], [0.0; 3]), &mut law),
        None
    );
    assert_eq!(
        r.update(0.0, &upset([0.0, 0.0, 0.1], [0.0, 3.9, 0.0]), &mut law),
        None
    );
    // a yaw rate alone is given up, never a reason
    assert_eq!(
        r.update(0.0, &upset([0.0, 0.0, 0.0], [0.0, 0.0, 20.0]), &mut law),
        None
    );
    match r.update(1.0, &upset([0.0, 0.7, 0.0], [0.0; 3]), &mut law) {
        Some(Transition::Entered(why)) => assert!(why.contains("tilt"), "{why}"),
        other => panic!("{other:?}"),
    }
    assert!(
        r.recovering() && r.reason().contains("0.700"),
        "{}",
        r.reason()
    );
    assert_eq!(
        r.update(1.1, &upset([0.0, 0.3, 0.0], [0.0; 3]), &mut law),
        None
    );
    assert_eq!(
        r.update(1.2, &upset([0.0, 0.1, 0.0], [0.0, 1.5, 0.0]), &mut law),
        None
    );
    assert!(r.recovering());
    let heading = 2.5;
    assert_eq!(
        r.update(1.5, &upset([heading, 0.1, 0.05], [0.5, 0.5, 9.0]), &mut law),
        Some(Transition::Exited { duration: 0.5 })
    );
    assert!(!r.recovering() && r.reason().is_empty());
    assert_eq!(law.op.x[0], heading);
    match r.update(2.0, &upset([0.0, 0.0, 0.0], [4.5, 0.0, 0.0]), &mut law) {
        Some(Transition::Entered(why)) => assert!(why.contains("body rates"), "{why}"),
        other => panic!("{other:?}"),
    }
}

/// Upside down with a big altitude error: the torque across the thrust axis
/// is delivered and the thrust is what is left; within the limits.
#[test]
fn the_allocation_keeps_tilt_before_thrust_within_the_limits() {
    let (d, law) = hexa_1();
    let rl = RecoveryLaw::new(&d, &law, RecoveryConfig::default());
    let p = d.frame().params();
    for (x, w) in [
        ([0.0, 0.0, PI - 0.3], [0.0, 0.0, 0.0]),
        ([0.0, 1.2, 0.4], [3.0, -5.0, 1.0]),
        ([0.3, -0.4, 0.9], [-6.0, 0.0, 8.0]),
    ] {
        let x_up = upset(x, w);
        let cmd = rl.command(&x_up, 80.0, 0.0);
        let rem = d.fault_set().remaining_motors();
        for j in 0..6 {
            if rem.contains(&j) {
                assert!(
                    cmd.u[j] >= p.u_min && cmd.u[j] <= p.u_max,
                    "{j}: {}",
                    cmd.u[j]
                );
            } else {
                assert_eq!(cmd.u[j], 0.0);
            }
        }
        assert!(cmd.u.iter().all(|v| v.is_finite()));
        // the body angular acceleration across the thrust axis points the thrust axis up
        let inertia = d.frame().inertia();
        let omega = Vector3::from(w);
        let tau = d.s_rot() * cmd.u;
        let wdot = (tau - omega.cross(&inertia.component_mul(&omega))).component_div(&inertia);
        let n = x_up.rotation.transpose() * Vector3::z();
        let towards = Vector3::new(-n[1], n[0], 0.0).normalize();
        let g = RecoveryConfig::default().gains;
        let rate_cmd = towards * (g.k_att * n[2].acos()).min(g.max_rate);
        let wanted = (rate_cmd - omega) * g.k_rate;
        let got = Vector3::new(wdot[0], wdot[1], 0.0);
        let wanted_xy = Vector3::new(wanted[0], wanted[1], 0.0);
        assert!(
            (got - wanted_xy).norm() < 0.05 * wanted_xy.norm() + 1.0,
            "{x:?}: {got} vs {wanted_xy}"
        );
    }
}

/// Where Theorem 8's law alone fails, the recovery brings the vehicle back:
/// over the upset grid of the spinning quad {2} (docs/recovery.md), some
/// upsets drop the linear law alone onto the ground from 50 m, and the
/// recovery levels every one of them. (Octo {2,5,8} upside down pitching at
/// 6 rad/s was such a case until the desaturation kept pitch and roll before
/// thrust: the linear law alone now comes back from it too.)
#[test]
fn recovery_succeeds_where_the_linear_law_alone_falls() {
    let frame = Frame::physical(FrameKind::Quad);
    let faults = FaultSet::new(FrameKind::Quad, &[2]).unwrap();
    let mut fell = 0;
    for (name, x0) in attitudes() {
        for w in rates() {
            let alone = fly_upset(None, &frame, faults, x0, w, 50.0, 8.0, 1e-3, 0.05).unwrap();
            if !(alone.touched_ground && alone.level_at.is_none()) {
                continue;
            }
            fell += 1;
            let with = fly_upset(
                Some(RecoveryConfig::default()),
                &frame,
                faults,
                x0,
                w,
                50.0,
                8.0,
                1e-3,
                0.05,
            )
            .unwrap();
            assert!(
                !with.touched_ground && with.level_at.is_some(),
                "{name} {w:?}: linear law alone {alone:?}; with recovery {with:?}"
            );
        }
    }
    assert!(
        fell > 0,
        "the linear law alone recovered every upset of the grid"
    );
    println!("quad {{2}}: {fell} upsets drop the linear law alone; the recovery levels each");
}

/// Rates beyond any number give a finite command within the limits, never NaN.
#[test]
fn absurd_rates_give_a_finite_command() {
    let (d, law) = hexa_1();
    let rl = RecoveryLaw::new(&d, &law, RecoveryConfig::default());
    for w in [
        [1e200, -1e200, 1e200],
        [f64::MAX, 0.0, 0.0],
        [0.0, 1e150, 1e160],
    ] {
        let cmd = rl.command(&upset([0.0, 2.0, 1.0], w), 50.0, 0.0);
        assert!(
            cmd.u
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0 && *v <= d.frame().params().u_max),
            "{w:?}: {:?}",
            cmd.u
        );
    }
}

/// The cheap entry check ([`RecoveryLaw::surely_inside_entry`]) never says
/// "inside" where the exact errors are at or beyond an entry bound, and it
/// does say it for most small upsets (else it would save nothing): a grid of
/// attitudes and rates around the hexa's operating point (motor 1 failed,
/// tilted and spinning), up to and past the bounds.
#[test]
fn the_cheap_entry_check_agrees_with_the_exact_errors() {
    let (d, law) = hexa_1();
    let rl = RecoveryLaw::new(&d, &law, RecoveryConfig::default());
    let b = RecoveryConfig::default().bounds;
    let (mut cheap, mut inside) = (0, 0);
    let angles = [
        -0.9, -0.6, -0.35, -0.1, -0.01, 0.0, 0.02, 0.2, 0.45, 0.59, 0.61, 1.0,
    ];
    let rate_set = [-4.5, -3.9, -1.0, 0.0, 0.3, 2.5, 3.99, 4.01];
    for &psi in &[0.0, 1.3, -2.8] {
        for &th in &angles {
            for &ph in &angles {
                for &p in &rate_set {
                    for &q in &rate_set {
                        let x = upset([psi, th, ph], [p, q, law.op.xdot[0]]);
                        let (tilt, rate) = rl.errors(&x);
                        let exact = tilt <= b.tilt_enter && rate <= b.rate_enter;
                        inside += exact as usize;
                        if rl.surely_inside_entry(&x) {
                            cheap += 1;
                            assert!(
                                exact,
                                "x {:?}: tilt {tilt}, rate {rate}",
                                [psi, th, ph, p, q]
                            );
                        }
                    }
                }
            }
        }
    }
    assert!(
        cheap * 2 > inside,
        "the cheap check said inside {cheap} times of {inside}"
    );
}
