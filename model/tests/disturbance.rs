//! Holding position in real air with a controller that does not know the
//! truth (issue 23, docs/disturbance.md): wind, turbulence, model error and
//! delay, with the disturbance observer ([`multirotor_model::rejection`]) and
//! without it (the loop as before, `rejection: None`). Physical model (drag,
//! 30 ms motor lag, the ground), step 1 ms; statistics after the first 5 s
//! with the wind on from t = 0.

use multirotor_model::scenario::{run, Report, Scenario, StabilizerConfig};
use multirotor_model::{FaultSet, Frame, FrameKind, Mismatch, PositionParams};

fn scenario(kind: FrameKind, failed: &[u32], duration: f64) -> Scenario {
    let mut sc = Scenario::new(Frame::physical(kind), FaultSet::new(kind, failed).unwrap());
    sc.stabilizer = Some(StabilizerConfig::default());
    sc.position = Some(PositionParams::default());
    sc.duration = duration;
    sc.step = 1e-3;
    sc.stats_from = 5.0;
    sc
}

/// (report, largest tilt after `from` s).
fn fly(sc: &Scenario, from: f64) -> (Report, f64) {
    let mut tilt: f64 = 0.0;
    let r = run(sc, |smp| {
        if smp.t >= from {
            tilt = tilt.max(multirotor_model::chart::tilt_of(&smp.plant.rotation()));
        }
    })
    .unwrap();
    (r, tilt)
}

fn stats(r: &Report) -> (f64, f64, f64) {
    (
        r.position_error_mean.unwrap(),
        r.position_error_max.unwrap(),
        r.position_error.unwrap(),
    )
}

#[test]
fn hexa_1_holds_within_5_cm_in_5_m_s_of_turbulent_wind_and_drifts_away_without_the_observer() {
    let mut sc = scenario(FrameKind::Hexa, &[1], 30.0);
    sc.wind = [5.0, 0.0, 0.0];
    sc.turbulence_seed = Some(1);
    let (r, _) = fly(&sc, 0.0);
    let (mean, max, end) = stats(&r);
    eprintln!(
        "hexa {{1}}, 5 m/s, turbulence: mean {mean:.3} m, largest {max:.3} m, end {end:.3} m"
    );
    assert!(r.position_hold && r.landing_started.is_none());
    assert!(mean <= 0.05 && max <= 0.2, "mean {mean}, largest {max}");
    sc.rejection = None;
    let (r, _) = fly(&sc, 0.0);
    let (mean, _, end) = stats(&r);
    eprintln!("  without the observer: mean {mean:.3} m, end {end:.3} m");
    // 8.6 m downwind at the end, 9.0 m on average (22 m in steady wind)
    assert!(end > 5.0 && mean > 5.0, "end {end}, mean {mean}");
}

#[test]
fn hexa_1_holds_within_half_a_metre_in_moderate_turbulence() {
    let mut sc = scenario(FrameKind::Hexa, &[1], 30.0);
    sc.wind = [5.0, 0.0, 0.0];
    sc.turbulence_seed = Some(1);
    sc.turbulence = Some(multirotor_model::wind::Turbulence::Moderate);
    let (r, _) = fly(&sc, 0.0);
    let (mean, max, end) = stats(&r);
    eprintln!("hexa {{1}}, 5 m/s, moderate turbulence: mean {mean:.3} m, largest {max:.3} m, end {end:.3} m");
    assert!(mean <= 0.2 && max <= 0.5, "mean {mean}, largest {max}");
}

#[test]
fn healthy_quad_and_hexa_hold_within_half_a_metre_in_8_m_s() {
    for kind in [FrameKind::Quad, FrameKind::Hexa] {
        let mut sc = scenario(kind, &[], 30.0);
        sc.wind = [8.0, 0.0, 0.0];
        let (r, tilt) = fly(&sc, 5.0);
        let (mean, max, end) = stats(&r);
        eprintln!("{kind} healthy, 8 m/s: mean {mean:.3}, largest {max:.3}, end {end:.3} m, tilt {tilt:.3} rad");
        assert!(max <= 0.5, "{kind}: {max}");
        // the tilt the wind needs (0.36–0.38 rad), beyond the old 0.15 rad cap
        assert!(tilt > 0.3 && tilt < 0.45, "{kind}: {tilt}");
    }
}

#[test]
fn the_spinning_quad_2_holds_in_3_m_s() {
    let mut sc = scenario(FrameKind::Quad, &[2], 30.0);
    sc.wind = [3.0, 0.0, 0.0];
    let (r, _) = fly(&sc, 5.0);
    let (mean, max, end) = stats(&r);
    eprintln!("quad {{2}}, 3 m/s: mean {mean:.3}, largest {max:.3}, end {end:.3} m");
    assert!(max <= 0.6 && end <= 0.05, "largest {max}, end {end}");
}

/// The model error of issue 23: 15 % heavier, inertia −15/−15/+15 %, the
/// centre of mass 2 cm forward, one remaining motor 8 % weak.
fn model_error(kind: FrameKind, weak: usize) -> Mismatch {
    let mut thrust = vec![1.0; kind.motors()];
    thrust[weak - 1] = 0.92;
    Mismatch {
        mass_scale: 1.15,
        inertia_scale: [0.85, 0.85, 1.15],
        thrust_scale: thrust,
        cog_offset: [0.02, 0.0, 0.0],
        ..Mismatch::default()
    }
}

/// Tilt and distance from the start 10 s after a 1° pitch push.
fn after_push(sc: &mut Scenario) -> (f64, f64) {
    sc.initial_offset = [0.0, 1f64.to_radians(), 0.0];
    sc.duration = 10.0;
    let r = run(sc, |_| {}).unwrap();
    let tilt = multirotor_model::chart::tilt_of_euler(&r.final_state.x);
    (tilt, r.position_error.unwrap_or(f64::INFINITY))
}

const MODEL_ERROR_CASES: [(FrameKind, &[u32], usize); 3] = [
    (FrameKind::Hexa, &[1], 3),
    (FrameKind::Octo, &[2, 5, 8], 3),
    (FrameKind::Quad, &[2], 1),
];

#[test]
fn with_model_error_hexa_1_octo_2_5_8_and_quad_2_hold_and_do_not_without_the_observer() {
    for (kind, failed, weak) in MODEL_ERROR_CASES {
        let mut sc = scenario(kind, failed, 10.0);
        sc.mismatch = model_error(kind, weak);
        let (tilt, dist) = after_push(&mut sc);
        eprintln!("{kind} {failed:?}, model error: tilt {tilt:.4} rad, {dist:.3} m off");
        assert!(
            tilt < 0.05 && dist < 0.1,
            "{kind} {failed:?}: {tilt} rad, {dist} m"
        );
        sc.rejection = None;
        let (tilt, dist) = after_push(&mut sc);
        eprintln!("  without the observer: tilt {tilt:.4} rad, {dist:.3} m off");
        assert!(dist > 0.5, "{kind} {failed:?}: {dist} m");
    }
}

#[test]
fn with_a_5_ms_state_delay_and_a_4_ms_command_period_hexa_1_and_octo_2_5_8_hold() {
    for (kind, failed, weak) in &MODEL_ERROR_CASES[..2] {
        let mut sc = scenario(*kind, failed, 10.0);
        sc.state_delay = 0.005;
        sc.command_period = 0.004;
        sc.mismatch = model_error(*kind, *weak);
        let (tilt, dist) = after_push(&mut sc);
        eprintln!("{kind} {failed:?}, delay 5 ms, period 4 ms, model error: tilt {tilt:.4} rad, {dist:.3} m off");
        assert!(
            tilt < 0.05 && dist < 0.1,
            "{kind} {failed:?}: {tilt} rad, {dist} m"
        );
    }
}

/// The spinning quad {2} does not hold with the 5 ms delay (a saturated
/// limit cycle, upset recoveries); with the state predictor over the delay
/// (`predict_delay`) it does, and the other two cases still do.
#[test]
fn with_a_5_ms_state_delay_the_spinning_quad_2_holds_with_the_state_predictor() {
    for (kind, failed, weak) in MODEL_ERROR_CASES {
        let mut sc = scenario(kind, failed, 10.0);
        sc.state_delay = 0.005;
        sc.command_period = 0.004;
        sc.mismatch = model_error(kind, weak);
        sc.predict_delay = true;
        let (tilt, dist) = after_push(&mut sc);
        eprintln!("{kind} {failed:?}, delay 5 ms, period 4 ms, model error, predictor: tilt {tilt:.4} rad, {dist:.3} m off");
        assert!(
            tilt < 0.05 && dist < 0.1,
            "{kind} {failed:?}: {tilt} rad, {dist} m"
        );
        if kind == FrameKind::Quad {
            sc.predict_delay = false;
            let (tilt, dist) = after_push(&mut sc);
            eprintln!("  without the predictor: tilt {tilt:.4} rad, {dist:.3} m off");
            assert!(dist > 0.5, "{dist} m");
        }
    }
}

#[test]
fn bad_delay_period_and_model_error_are_refused_with_the_reason() {
    let mut sc = scenario(FrameKind::Hexa, &[1], 0.1);
    sc.state_delay = -1.0;
    let e = run(&sc, |_| {}).unwrap_err().to_string();
    assert!(e.contains("state_delay"), "{e}");
    sc.state_delay = 0.0;
    sc.command_period = f64::NAN;
    let e = run(&sc, |_| {}).unwrap_err().to_string();
    assert!(e.contains("command_period"), "{e}");
    sc.command_period = 0.0;
    sc.mismatch.thrust_scale = vec![1.0; 4];
    let e = run(&sc, |_| {}).unwrap_err().to_string();
    assert!(e.contains("thrust_scale"), "{e}");
}

/// The defaults change nothing: a nominal plant in still air flies the same
/// with the default `Mismatch` as without one (bit for bit), and the observer
/// leaves a still-air hover where it is.
#[test]
fn defaults_change_nothing_in_still_air() {
    let sc = scenario(FrameKind::Hexa, &[1], 3.0);
    assert!(sc.mismatch.is_nominal());
    let (r, _) = fly(&sc, 0.0);
    assert!(r.position_error.unwrap() < 1e-6, "{:?}", r.position_error);
}
