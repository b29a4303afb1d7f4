//! Position hold, go-to and landing on top of the attitude law
//! ([`multirotor_model::position`], docs/position.md): the figures of issue 11
//! in the physical model (drag, 30 ms motor lag, the ground).

use multirotor_model::scenario::{run, Report, Scenario, StabilizerConfig};
use multirotor_model::{FaultSet, Frame, FrameKind, PositionParams};

fn scenario(kind: FrameKind, failed: &[u32], offset: [f64; 3], duration: f64) -> Scenario {
    let f = Frame::physical(kind);
    let mut sc = Scenario::new(f, FaultSet::new(kind, failed).unwrap());
    sc.stabilizer = Some(StabilizerConfig::default());
    sc.position = Some(PositionParams::default());
    sc.initial_offset = offset;
    sc.duration = duration;
    sc.step = 1e-3;
    sc
}

/// Run and return the report with the time (s) after which the vehicle stays
/// within `radius` (m) of its start and below `speed` (m/s).
fn settle(sc: &Scenario, radius: f64, speed: f64) -> (Report, Option<f64>, f64) {
    let p0 = sc.initial_position;
    let mut settled: Option<f64> = None;
    let mut peak: f64 = 0.0;
    let r = run(sc, |smp| {
        let s = smp.plant.state_vector();
        let d = ((s[6] - p0[0]).powi(2) + (s[7] - p0[1]).powi(2) + (s[8] - p0[2]).powi(2)).sqrt();
        let v = (s[9].powi(2) + s[10].powi(2) + s[11].powi(2)).sqrt();
        peak = peak.max(d);
        if d <= radius && v <= speed {
            settled.get_or_insert(smp.t);
        } else {
            settled = None;
        }
    })
    .unwrap();
    (r, settled, peak)
}

#[test]
fn hexa_1_comes_back_within_1_cm_after_a_pitch_disturbance() {
    let sc = scenario(FrameKind::Hexa, &[1], [0.0, 1f64.to_radians(), 0.0], 20.0);
    let (r, settled, peak) = settle(&sc, 0.01, 0.005);
    eprintln!(
        "hexa {{1}}: peak {peak:.4} m, settled at {settled:?}, end {:?} {:?}",
        r.final_state.r, r.final_state.rdot
    );
    assert!(r.position_hold, "{:?}", r.position_hold_error);
    assert!(settled.is_some_and(|t| t < 20.0), "{settled:?}");
    assert_eq!(r.degraded_steps, 0);
}

#[test]
fn octo_2_5_8_comes_back_within_1_cm_after_a_roll_disturbance() {
    let sc = scenario(
        FrameKind::Octo,
        &[2, 5, 8],
        [0.0, 0.0, 1f64.to_radians()],
        20.0,
    );
    let (r, settled, peak) = settle(&sc, 0.01, 0.005);
    eprintln!(
        "octo {{2,5,8}}: peak {peak:.4} m, settled at {settled:?}, end {:?}",
        r.final_state.r
    );
    assert!(r.position_hold, "{:?}", r.position_hold_error);
    assert!(settled.is_some_and(|t| t < 20.0), "{settled:?}");
    assert_eq!(r.degraded_steps, 0);
}

#[test]
fn spinning_quad_2_holds_within_5_cm() {
    let sc = scenario(FrameKind::Quad, &[2], [0.0, 0.02, 0.0], 30.0);
    let (r, _, peak) = settle(&sc, 0.05, 1.0);
    let e = r.position_error.unwrap();
    eprintln!(
        "quad {{2}}: peak {peak:.4} m, error after 30 s {e:.4} m, psi_dot {}",
        r.final_state.xdot[0]
    );
    assert!(r.position_hold, "{:?}", r.position_hold_error);
    assert!(e < 0.05, "{e}");
    assert!(
        r.final_state.xdot[0] < -7.0,
        "still spinning: {:?}",
        r.final_state.xdot
    );
}

#[test]
fn without_position_hold_the_same_disturbance_drifts_away() {
    let mut sc = scenario(FrameKind::Hexa, &[1], [0.0, 1f64.to_radians(), 0.0], 20.0);
    sc.position = None;
    let r = run(&sc, |_| {}).unwrap();
    let d = r.final_state.r[0].hypot(r.final_state.r[1]);
    assert!(!r.position_hold && r.position_error.is_none());
    assert!(d > 0.05, "{d}");
}

#[test]
fn hexa_1_goes_to_a_goal_and_lands_there_gently_then_takes_off() {
    let mut sc = scenario(FrameKind::Hexa, &[1], [0.0; 3], 60.0);
    sc.goals = vec![(1.0, [2.0, -1.0, 4.0]), (45.0, [2.0, -1.0, 2.0])];
    sc.land_at = Some(21.0);
    let mut at_goal: Option<f64> = None;
    let mut peak_tilt: f64 = 0.0;
    let mut landed_at = None;
    let r = run(&sc, |smp| {
        let s = smp.plant.state_vector();
        let d = ((s[6] - 2.0).powi(2) + (s[7] + 1.0).powi(2) + (s[8] - 4.0).powi(2)).sqrt();
        if smp.t < 21.0 && d <= 0.15 {
            at_goal.get_or_insert(smp.t);
        }
        peak_tilt = peak_tilt.max(s[1].abs().max(s[2].abs()));
        if smp.t > 21.0 && smp.t < 45.0 && smp.plant.on_ground() {
            landed_at.get_or_insert((smp.t, [s[6], s[7]]));
        }
    })
    .unwrap();
    eprintln!("goal reached at {at_goal:?}, peak tilt {peak_tilt:.3}, landed {landed_at:?}, touchdown {:?}", r.touchdown);
    assert!(at_goal.is_some_and(|t| t < 21.0), "{at_goal:?}");
    assert!(peak_tilt <= 0.15 + 0.03, "{peak_tilt}");
    let (_, xy) = landed_at.expect("lands");
    assert!(
        (xy[0] - 2.0).abs() < 0.05 && (xy[1] + 1.0).abs() < 0.05,
        "{xy:?}"
    );
    // the last touchdown is the landing's (the take-off does not touch down again)
    let td = r.touchdown.unwrap();
    assert!(td.time > 21.0 && td.time < 45.0, "{td:?}");
    assert!(td.impact_speed <= 0.5, "{td:?}");
    // a goal with z > 0 takes off again: back in the air at 2 m
    assert!(!r.on_ground && !r.landed);
    assert!(
        (r.final_state.r[2] - 2.0).abs() < 0.05,
        "{:?}",
        r.final_state.r
    );
    assert!(r.position_error.unwrap() < 0.05);
    assert_eq!(r.degraded_steps, 0);
}

#[test]
fn landed_means_on_the_ground_with_the_motors_off() {
    let mut sc = scenario(FrameKind::Octo, &[2, 5, 8], [0.0; 3], 15.0);
    sc.land_at = Some(0.5);
    sc.goals = vec![(14.0, [0.0, 0.0, 0.0])];
    let r = run(&sc, |_| {}).unwrap();
    assert!(r.landed && r.on_ground, "{r:?}");
    assert!(
        r.rpm.iter().all(|&w| w < 1.0),
        "motor lag spins down: {:?}",
        r.rpm
    );
    // z = 0 on the ground cannot take off
    assert_eq!(r.refused_goals.len(), 1, "{:?}", r.refused_goals);
    assert!(r.refused_goals[0].1.contains("take off"));
}

#[test]
fn a_fault_set_that_cannot_hold_lands_without_position_hold() {
    let sc = scenario(FrameKind::Hexa, &[1, 2], [0.0, 0.01, 0.0], 15.0);
    let r = run(&sc, |_| {}).unwrap();
    assert!(r.cannot_hold && !r.position_hold);
    assert!(r.position_hold_error.unwrap().contains("cannot hold"));
    assert!(r.touchdown.unwrap().impact_speed <= 0.5);
}

#[test]
fn a_spinning_octo_with_little_thrust_left_climbs_within_its_headroom() {
    // octo {1,3,5,6,7} spins at ψ̇* = 11.5 rad/s on motors 4 and 8, which
    // leave 0.42 m/s² of vertical acceleration: a climb at the default
    // 1 m/s² saturated them, changed the spin and lost the attitude; the
    // move is kept within 40 % of the headroom
    let mut sc = scenario(FrameKind::Octo, &[1, 3, 5, 6, 7], [0.0; 3], 25.0);
    sc.goals = vec![(0.0, [2.0, -1.0, 4.0])];
    let r = run(&sc, |_| {}).expect("not lost");
    let e = r.position_error.unwrap();
    assert!(e < 0.05, "{e}");
    assert!(
        (r.final_state.xdot[0] - 11.533).abs() < 0.01,
        "{:?}",
        r.final_state.xdot
    );
}
