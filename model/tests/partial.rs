//! Partial faults ([`multirotor_model::partial`], docs/partial_faults.md): a
//! motor that gives part of its thrust and moment, one stuck at a speed, and
//! a failed motor that spins down. The plant's truth and what the allocator
//! and the stabilizer assume are separate inputs; here the controller is told
//! the partial faults when they strike, as it is told the fault set.

use multirotor_model::dynamics::Wrench;
use multirotor_model::integrate::PHYSICAL_FAILED_MOTOR_TIME_CONSTANT;
use multirotor_model::partial::allocate;
use multirotor_model::scenario::{run, Scenario, StabilizerConfig};
use multirotor_model::{
    Dynamics, FaultSet, FaultType, FlightState, Frame, FrameKind, MotorVector, PartialFaults,
    Plant, State,
};

fn partial(frame: &Frame, d: &[(u32, f64)], s: &[(u32, f64)]) -> PartialFaults {
    PartialFaults::new(frame, &FaultSet::none(frame.kind()), d, s).unwrap()
}

/// The plant's degraded motor (its truth) and the controller's known one
/// (the frame's scaled columns) are the same model: equal right-hand sides.
#[test]
fn the_plant_and_the_controller_model_a_degraded_motor_alike() {
    for kind in [FrameKind::Quad, FrameKind::Hexa, FrameKind::Octo] {
        let frame = Frame::physical(kind);
        let none = FaultSet::none(kind);
        let p = partial(&frame, &[(2, 0.6), (kind.motors() as u32, 0.3)], &[]);
        let plant = Dynamics::new(frame.clone(), none)
            .unwrap()
            .with_partial_faults(&p);
        let known =
            Dynamics::new(frame.with_effectiveness(&p.effectiveness()).unwrap(), none).unwrap();
        let s = State {
            x: [0.3, -0.2, 0.4],
            xdot: [1.0, -2.0, 0.5],
            r: [0.0, 0.0, 5.0],
            rdot: [3.0, -1.0, 0.5],
        }
        .to_vector();
        let u = MotorVector::from_fn(|j, _| 2.0e7 + 3.0e6 * j as f64);
        let a = plant.rhs(&s, &plant.motor_inputs(&u), &Wrench::default());
        let b = known.rhs(&s, &known.motor_inputs(&u), &Wrench::default());
        assert!((a - b).norm() <= 1e-12 * a.norm(), "{kind}: {a} vs {b}");
        // and the degraded motor gives η of what it gave
        let healthy = Dynamics::new(frame.clone(), none).unwrap();
        let one = MotorVector::from_fn(|j, _| if j == 1 { 4.0e7 } else { 0.0 });
        let f_healthy = healthy.motor_output(&one).force()[2];
        let f_plant = plant.motor_output(&one).force()[2];
        assert!((f_plant / f_healthy - 0.6).abs() < 1e-12);
    }
}

/// A stuck motor ignores its command; the others follow theirs.
#[test]
fn a_stuck_motor_ignores_its_command() {
    let frame = Frame::physical(FrameKind::Hexa)
        .with_motor_time_constant(0.0)
        .unwrap();
    let p = partial(&frame, &[], &[(2, 5130.0)]);
    let d = Dynamics::new(frame.clone(), FaultSet::none(FrameKind::Hexa))
        .unwrap()
        .with_partial_faults(&p);
    let mut plant = Plant::new(
        d,
        State::at_rest([0.0; 3], [0.0, 0.0, 3.0]),
        MotorVector::zeros(),
    )
    .unwrap();
    let cmd = MotorVector::repeat(1.0e7);
    plant.step(1e-4, &cmd).unwrap();
    assert_eq!(plant.motor_u()[1], 5130.0 * 5130.0);
    assert_eq!(plant.motor_u()[0], 1.0e7);
}

/// A failed motor spinning down follows `I_r ω̇ = −k_M ω²`: from the hover
/// speed it is at half of it after the time constant, a third after twice
/// it, whatever the step; with 0 it stops at once (the thesis).
#[test]
fn a_failed_motor_spins_down_as_its_drag_brakes_it() {
    let tau = PHYSICAL_FAILED_MOTOR_TIME_CONSTANT;
    let frame = Frame::physical(FrameKind::Hexa);
    let hover = frame.hover_u();
    let kind = FrameKind::Hexa;
    for h in [1e-4, 1e-3] {
        let d = Dynamics::new(frame.clone(), FaultSet::none(kind)).unwrap();
        let mut plant = Plant::new(
            d,
            State::at_rest([0.0; 3], [0.0, 0.0, 50.0]),
            MotorVector::repeat(hover),
        )
        .unwrap()
        .with_failed_motor_time_constant(tau)
        .unwrap();
        plant
            .set_fault_set(FaultSet::new(kind, &[1]).unwrap())
            .unwrap();
        assert_eq!(plant.fault_set().failed_motors(), vec![1]);
        let cmd = MotorVector::repeat(hover);
        let steps = (tau / h).round() as usize;
        for _ in 0..steps {
            plant.step(h, &cmd).unwrap();
        }
        let w = plant.motor_u()[0].sqrt() / hover.sqrt();
        assert!((w - 0.5).abs() < 1e-9, "h = {h}: ω/ω_h = {w} after τ");
        for _ in 0..steps {
            plant.step(h, &cmd).unwrap();
        }
        let w = plant.motor_u()[0].sqrt() / hover.sqrt();
        assert!(
            (w - 1.0 / 3.0).abs() < 1e-9,
            "h = {h}: ω/ω_h = {w} after 2τ"
        );
        // while it turns it still lifts: the plant is not the one without motor 1
        let gone = Dynamics::new(frame.clone(), FaultSet::new(kind, &[1]).unwrap()).unwrap();
        let here = plant.dynamics().motor_output(plant.motor_u()).force()[2];
        assert!(here > gone.motor_output(plant.motor_u()).force()[2]);
    }
    // 0: stops at once
    let d = Dynamics::new(frame.clone(), FaultSet::none(kind)).unwrap();
    let mut plant = Plant::new(
        d,
        State::at_rest([0.0; 3], [0.0, 0.0, 50.0]),
        MotorVector::repeat(hover),
    )
    .unwrap();
    plant
        .set_fault_set(FaultSet::new(kind, &[1]).unwrap())
        .unwrap();
    assert_eq!(plant.motor_u()[0], 0.0);
    assert!(Plant::new(
        Dynamics::new(frame, FaultSet::none(kind)).unwrap(),
        State::at_rest([0.0; 3], [0.0, 0.0, 1.0]),
        MotorVector::zeros()
    )
    .unwrap()
    .with_failed_motor_time_constant(-1.0)
    .is_err());
}

/// The quad keeps yaw (type I) only while the weak motor can still give a
/// quarter of the weight: η ≥ m g / (4 k_F u_max) ≈ 0.23 (its square
/// system has one solution, every motor at m g / (4 k_F) of thrust).
#[test]
fn the_quad_keeps_type_i_down_to_a_quarter_of_the_weight() {
    let frame = Frame::physical(FrameKind::Quad);
    let p = frame.params();
    let bound = p.mass * p.g / (4.0 * p.k_f * p.u_max);
    assert!((bound - 0.23).abs() < 0.01, "bound {bound}");
    let none = FaultSet::none(FrameKind::Quad);
    let at = |eta: f64| {
        allocate(
            &frame,
            none,
            &partial(&frame, &[(1, eta)], &[]),
            &FlightState::hover(),
            None,
        )
        .unwrap()
    };
    let above = at(bound * 1.01);
    assert_eq!(above.fault_type, FaultType::TypeI, "{}", above.message);
    assert!(above.is_feasible());
    let below = at(bound * 0.99);
    assert!(
        below.fault_type != FaultType::TypeI || !below.is_feasible(),
        "{:?} {}",
        below.fault_type,
        below.message
    );
}

fn flight(
    kind: FrameKind,
    p: &[(u32, f64)],
    s: &[(u32, f64)],
    at: f64,
    duration: f64,
) -> (f64, f64) {
    let frame = Frame::physical(kind);
    let mut sc = Scenario::new(frame.clone(), FaultSet::none(kind));
    sc.partial = partial(&frame, p, s);
    sc.partial_at = Some(at);
    sc.stabilizer = Some(StabilizerConfig::default());
    sc.position = Some(Default::default());
    sc.duration = duration;
    sc.step = 5e-4;
    let mut max_tilt: f64 = 0.0;
    let r = run(&sc, |smp| {
        max_tilt = max_tilt.max(smp.plant.rotation()[(2, 2)].clamp(-1.0, 1.0).acos());
    })
    .unwrap();
    assert!(r.stabilizer_error.is_none(), "{:?}", r.stabilizer_error);
    let e = r.final_state.r;
    (
        max_tilt,
        (e[0].powi(2) + e[1].powi(2) + (e[2] - 3.0).powi(2)).sqrt(),
    )
}

/// Known partial faults striking at t = 2 s: a hexa motor at 60 %, an octo
/// motor at 60 %, a hexa motor stuck at the hover speed + 20 %, each held.
#[test]
fn known_partial_faults_are_held() {
    for (kind, d, s) in [
        (FrameKind::Hexa, vec![(3, 0.6)], vec![]),
        (FrameKind::Octo, vec![(5, 0.6)], vec![]),
        (FrameKind::Hexa, vec![], vec![(2, 5130.0)]),
    ] {
        let (tilt, err) = flight(kind, &d, &s, 2.0, 6.0);
        assert!(tilt < 0.05, "{kind} {d:?} {s:?}: tilt {tilt}");
        assert!(
            err < 0.05,
            "{kind} {d:?} {s:?}: ends {err} m from where it held"
        );
    }
}

/// Entries of the tolerance table (docs/partial_faults.md), each bound
/// confirmed by a flight 0.02 above (held in its class) and below (not).
#[test]
fn tolerance_bounds_are_confirmed_by_flights() {
    use multirotor_model::sweep::SweepConfig;
    use multirotor_model::tolerance::entry;
    let cfg = SweepConfig::default();
    let quad = Frame::physical(FrameKind::Quad);
    let e = entry(&quad, FaultSet::none(FrameKind::Quad), 0, 1e-3, 0.02, &cfg).unwrap();
    let p = quad.params();
    let bound = p.mass * p.g / (4.0 * p.k_f * p.u_max);
    assert!((e.type_i.unwrap() - bound).abs() <= 1e-3, "{e:?}");
    assert_eq!(
        e.held,
        Some(0.0),
        "the quad with a motor failed spins, held"
    );
    let hexa = Frame::physical(FrameKind::Hexa);
    let e = entry(
        &hexa,
        FaultSet::new(FrameKind::Hexa, &[1, 3]).unwrap(),
        1,
        1e-3,
        0.02,
        &cfg,
    )
    .unwrap();
    assert!((e.type_i.unwrap() - 0.549).abs() < 2e-3, "{e:?}");
    assert!((e.held.unwrap() - 0.366).abs() < 2e-3, "{e:?}");
    assert_eq!(e.flights.len(), 4);
    assert!(e.flights.iter().all(|c| c.agrees), "{:?}", e.flights);
    // a single complete failure of the hexa is held: every entry of its intact set is 0
    let e = entry(&hexa, FaultSet::none(FrameKind::Hexa), 3, 1e-3, 0.02, &cfg).unwrap();
    assert_eq!((e.type_i, e.held), (Some(0.0), Some(0.0)));
}

fn pair_landing(
    fail_at: Option<f64>,
    tau: f64,
    telemetry: bool,
    offset: [f64; 3],
) -> (f64, f64, f64) {
    let kind = FrameKind::Hexa;
    let mut sc = Scenario::new(Frame::physical(kind), FaultSet::new(kind, &[1, 2]).unwrap());
    sc.fail_at = fail_at;
    sc.failed_motor_time_constant = tau;
    sc.esc_telemetry = telemetry;
    sc.initial_offset = offset;
    sc.stabilizer = Some(StabilizerConfig::default());
    sc.position = Some(Default::default());
    sc.initial_position = [0.0, 0.0, 10.0];
    sc.duration = 40.0;
    sc.step = 1e-3;
    let mut max_tilt: f64 = 0.0;
    let r = run(&sc, |smp| {
        max_tilt = max_tilt.max(smp.plant.rotation()[(2, 2)].clamp(-1.0, 1.0).acos());
    })
    .unwrap();
    let td = r.touchdown.expect("it lands");
    assert!(r.on_ground);
    (max_tilt, td.impact_speed, td.horizontal_speed)
}

/// The hexa adjacent pair {1, 2} cannot hold and lands (docs/physics.md).
/// Its landing steers the horizontal velocity too: from a 0.02 rad push in
/// any direction it touches down at ≤ 0.5 m/s vertically and ≤ 1 m/s
/// horizontally (5.9 m/s before); failed in flight, its rotors spinning
/// down, it does not flip when the controller reads their speeds (ESC
/// telemetry) or predicts them with the plant's time constant, and it
/// flips when it assumes they stop at once (the thesis's model).
#[test]
fn a_landing_that_cannot_hold_does_not_slide_and_a_pair_failing_in_flight_does_not_flip() {
    for offset in [
        [0.0, 0.02, 0.0],
        [0.0, -0.02, 0.0],
        [0.0, 0.0, 0.02],
        [0.0, 0.0, -0.02],
    ] {
        let (tilt, v, h) = pair_landing(None, 0.0, false, offset);
        assert!(
            v <= 0.5 && h <= 1.0 && tilt < 0.1,
            "push {offset:?}: {v} m/s, {h} m/s, tilt {tilt}"
        );
    }
    let tau = PHYSICAL_FAILED_MOTOR_TIME_CONSTANT;
    for telemetry in [true, false] {
        let (tilt, v, h) = pair_landing(Some(1.0), tau, telemetry, [0.0; 3]);
        assert!(
            tilt < 0.5 && v <= 0.5 && h <= 1.0,
            "telemetry {telemetry}: tilt {tilt}, {v} m/s, {h} m/s"
        );
    }
    // the truth's rotors twice as slow as the telemetry-less controller believes: the
    // telemetry reads them anyway
    let (tilt, _, h) = pair_landing(Some(1.0), 2.0 * tau, true, [0.0; 3]);
    assert!(tilt < 0.5 && h <= 1.0, "tilt {tilt}, {h} m/s");
    // the controller that assumes the thesis's instant stop is flipped by the spin-down
    let kind = FrameKind::Hexa;
    let mut sc = Scenario::new(Frame::physical(kind), FaultSet::new(kind, &[1, 2]).unwrap());
    sc.fail_at = Some(1.0);
    sc.failed_motor_time_constant = tau;
    sc.assumed_failed_motor_time_constant = Some(0.0);
    sc.stabilizer = Some(StabilizerConfig::default());
    sc.initial_position = [0.0, 0.0, 10.0];
    sc.duration = 4.0;
    sc.step = 1e-3;
    let mut max_tilt: f64 = 0.0;
    run(&sc, |smp| {
        max_tilt = max_tilt.max(smp.plant.rotation()[(2, 2)].clamp(-1.0, 1.0).acos());
    })
    .unwrap();
    assert!(max_tilt > 1.0, "max tilt {max_tilt}");
}
