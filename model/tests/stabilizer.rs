//! Theorems 7 and 8 on the thesis's chapter 6 example and beyond.

use multirotor_model::feedback::Saturation;
use multirotor_model::gain::{closed_loop_poles, design, GainMatrix};
use multirotor_model::linearize::{linearize, OperatingPoint};
use multirotor_model::scenario::{run, Scenario, StabilizerConfig};
use multirotor_model::{
    Allocator, Dynamics, FaultSet, FlightState, Frame, FrameKind, GainDesign, PolePair, Poles,
    RowSet,
};

fn hexa_motor1() -> (Dynamics, multirotor_model::Allocation) {
    let frame = Frame::thesis(FrameKind::Hexa);
    let faults = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
    let a = Allocator::new(frame.clone(), faults)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    (Dynamics::new(frame, faults).unwrap(), a)
}

/// (6.18) as printed: rows motors 2..6, columns ψ, θ, φ, ψ̇, θ̇, φ̇.
const K_618: [[f64; 6]; 5] = [
    [0.8273, -0.0336, -0.0591, 0.0083, -0.0003, -0.0006],
    [-0.8273, 0.0336, -0.0591, -0.0083, 0.0003, -0.0006],
    [1.6546, 0.1346, 0.0, 0.0165, 0.0013, 0.0],
    [-0.8273, 0.0336, 0.0591, -0.0083, 0.0003, 0.0006],
    [0.8273, -0.0336, 0.0591, 0.0083, -0.0003, 0.0006],
];

fn printed_gain(negate_theta: bool) -> GainMatrix {
    let mut k = GainMatrix::zeros();
    for (r, row) in K_618.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            let s = if negate_theta && (c == 1 || c == 4) {
                -1.0
            } else {
                1.0
            };
            k[(r + 1, c)] = s * v * 1e11;
        }
    }
    k
}

#[test]
fn thesis_gain_618_is_unstable_and_ours_places_the_poles() {
    let (d, a) = hexa_motor1();
    let lin = linearize(&d, &OperatingPoint::from_allocation(&a).unwrap()).unwrap();
    // hover-like point: f_x and f_ẋ vanish
    assert!(
        lin.f_x().norm() < 1e-6 && lin.f_xdot().norm() < 1e-6,
        "{} {}",
        lin.f_x(),
        lin.f_xdot()
    );
    let rot: Vec<usize> = (0..6).collect();
    let printed = closed_loop_poles(&lin, &printed_gain(false), &rot);
    let worst = printed.iter().map(|p| p.re).fold(f64::MIN, f64::max);
    assert!(
        (worst - 511.0).abs() < 5.0,
        "printed (6.18) should have an eigenvalue near +511, got {worst}"
    );

    let gain = design(
        &lin,
        RowSet::All,
        &GainDesign::Poles(Poles::thesis()),
        false,
    )
    .unwrap();
    assert_eq!(gain.rank, 6);
    let mut re: Vec<f64> = gain.poles.iter().map(|p| p.re).collect();
    re.sort_by(f64::total_cmp);
    for (got, want) in re
        .iter()
        .zip([-300.0, -300.0, -300.0, -150.0, -150.0, -150.0])
    {
        assert!((got - want).abs() < 1e-6 * 300.0, "poles {re:?}");
    }
    assert!(gain.poles.iter().all(|p| p.im.abs() < 1e-6));
    // and it is (6.18) with the θ, θ̇ columns negated, to the printed digits
    let fixed = printed_gain(true);
    for r in 1..6 {
        for c in 0..6 {
            assert!(
                (gain.k[(r, c)] - fixed[(r, c)]).abs() <= 0.00005e11 + 1e-9 * fixed[(r, c)].abs(),
                "K[{r},{c}] = {:e}, corrected (6.18) {:e}",
                gain.k[(r, c)],
                fixed[(r, c)]
            );
        }
    }
    let (rows, cols, _) = gain.reduced();
    assert_eq!((rows, cols), (5, 6));
    let fixed_poles = closed_loop_poles(&lin, &fixed, &rot);
    assert!(
        fixed_poles.iter().all(|p| p.re < 0.0),
        "corrected (6.18) stabilizes: {fixed_poles:?}"
    );
}

fn chapter6(u_min: f64, saturation: Saturation) -> multirotor_model::Report {
    let frame = Frame::thesis(FrameKind::Hexa)
        .with_limits(u_min, 1e12)
        .unwrap();
    let mut sc = Scenario::new(frame, FaultSet::new(FrameKind::Hexa, &[1]).unwrap());
    sc.duration = 0.1;
    sc.step = 1e-5;
    sc.initial_offset = [0.00174533, 0.0, 0.0];
    sc.stabilizer = Some(StabilizerConfig {
        saturation,
        ..StabilizerConfig::thesis()
    });
    run(&sc, |_| {}).unwrap()
}

#[test]
fn chapter_6_run_converges_unclamped_but_not_with_u_nonnegative() {
    let free = chapter6(-1e12, Saturation::Clamp);
    let s = free.final_state;
    assert!(
        s.x[0].abs() < 1e-6 && s.xdot[0].abs() < 1e-4,
        "converged in 0.1 s: {s:?}"
    );
    assert_eq!(free.saturated_steps, 0);
    let clamped = chapter6(0.0, Saturation::Clamp);
    let c = clamped.final_state;
    let err_clamped = c.x[0].abs() + c.x[1].abs() + c.x[2].abs();
    assert!(
        err_clamped > 1e-3,
        "with u ≥ 0 enforced the thesis loop does not converge: {c:?}"
    );
    assert!(clamped.saturated_steps > 0);
}

#[test]
fn saturation_aware_feedback_beats_plain_clamping() {
    let clamp = chapter6(0.0, Saturation::Clamp);
    let prio = chapter6(0.0, Saturation::Prioritized);
    let tilt = |r: &multirotor_model::Report| r.final_state.x[1].abs() + r.final_state.x[2].abs();
    eprintln!(
        "clamp: final {:?} max dev {:.3e}; prioritized: final {:?} max dev {:.3e}",
        clamp.final_state,
        clamp.max_attitude_deviation,
        prio.final_state,
        prio.max_attitude_deviation
    );
    assert!(
        tilt(&prio) < 0.1 * tilt(&clamp),
        "tilt after 0.1 s: prioritized {} vs clamp {}",
        tilt(&prio),
        tilt(&clamp)
    );
}

#[test]
fn default_poles_keep_one_degree_within_limits() {
    let one_degree = |axis: usize, sign: f64, cfg: StabilizerConfig| {
        let mut sc = Scenario::new(
            Frame::thesis(FrameKind::Hexa),
            FaultSet::new(FrameKind::Hexa, &[1]).unwrap(),
        );
        sc.duration = 5.0;
        sc.step = 2.5e-4;
        sc.initial_offset[axis] = sign * 1f64.to_radians();
        sc.stabilizer = Some(cfg);
        run(&sc, |_| {}).unwrap()
    };
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let r = one_degree(axis, sign, StabilizerConfig::default());
            eprintln!(
                "axis {axis} sign {sign}: saturated {} degraded {} of {} steps",
                r.saturated_steps, r.degraded_steps, r.steps
            );
            assert_eq!(
                r.degraded_steps, 0,
                "axis {axis} {sign}°: thrust/pitch/roll lost to the limits"
            );
            let s = r.final_state;
            if axis == 0 {
                // One-sided yaw: with motor 1 failed, hover forces u4 = 0 and ψ̈ < 0 at
                // zero tilt and constant thrust needs u4 < 0. Braking a yaw rate of one
                // sign is impossible, so the law holds yaw instead of correcting it: the
                // error must not grow, and tilt and altitude must not suffer.
                assert!((s.x[0] - sign * 1f64.to_radians()).abs() < 1e-3, "{s:?}");
                assert!(s.xdot[0].abs() < 1e-4, "{s:?}");
                assert!(s.x[1].abs() < 1e-3 && s.x[2].abs() < 1e-3, "{s:?}");
            } else {
                // tilt comes back; the yaw that tilt corrections leak in can only grow
                // (same one-sided authority) and stays a slow drift
                assert!(
                    s.x[1].abs() < 1e-3 && s.x[2].abs() < 1e-3,
                    "axis {axis} not back: {s:?}"
                );
                assert!(
                    s.xdot[0] >= -1e-9 && s.xdot[0] < 0.02,
                    "yaw rate {}",
                    s.xdot[0]
                );
            }
            assert!(
                r.max_altitude_deviation < 0.05,
                "axis {axis}: altitude {}",
                r.max_altitude_deviation
            );
        }
    }
    // the thesis's poles cannot: the same degree on pitch loses thrust/pitch/roll to the limits
    let thesis = StabilizerConfig {
        altitude_hold: true,
        ..StabilizerConfig::thesis()
    };
    let r = one_degree(1, 1.0, thesis);
    assert!(
        r.degraded_steps > 0,
        "thesis poles at 1°: {} degraded",
        r.degraded_steps
    );
}

#[test]
fn one_sided_yaw_is_detected() {
    let (d, a) = hexa_motor1();
    let law =
        multirotor_model::scenario::stabilizer_for(&d, &a, &StabilizerConfig::default()).unwrap();
    let (lo, hi) = law.yaw_authority();
    assert!(law.yaw_is_one_sided() && !law.yaw_controlled(), "{lo} {hi}");
    assert!(
        lo.abs() < 1e-9 && hi > 0.1,
        "yaw authority ({lo}, {hi}) rad/s²"
    );
    // the intact hexa has it both ways
    let frame = Frame::thesis(FrameKind::Hexa);
    let none = FaultSet::none(FrameKind::Hexa);
    let a = Allocator::new(frame.clone(), none)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    let law = multirotor_model::scenario::stabilizer_for(
        &Dynamics::new(frame, none).unwrap(),
        &a,
        &StabilizerConfig::default(),
    )
    .unwrap();
    assert!(!law.yaw_is_one_sided() && law.yaw_controlled());
}

#[test]
fn lqr_gain_stabilizes_and_is_controllable() {
    let (d, a) = hexa_motor1();
    let lin = linearize(&d, &OperatingPoint::from_allocation(&a).unwrap()).unwrap();
    let w = multirotor_model::LqrWeights {
        q: [1.0, 10.0, 10.0, 0.1, 0.1, 0.1, 1.0, 0.1],
        r: 100.0,
    };
    let g = design(&lin, RowSet::All, &GainDesign::Lqr(w), true).unwrap();
    assert_eq!(g.rank, 8);
    assert!(g.is_stable(), "{:?}", g.poles);
    // really closed: a gain scaled wrongly leaves the open loop's double
    // integrators, whose eigenvalues round to ±1e-15
    assert!(g.poles.iter().all(|p| p.re < -0.1), "{:?}", g.poles);
    let bad = Poles::attitude(PolePair(1.0, -2.0), PolePair(-1.0, -1.0));
    assert!(design(&lin, RowSet::All, &GainDesign::Poles(bad), true).is_err());
}

/// The law of the hover allocation of `failed` on `kind` (None: infeasible).
fn hover_law(kind: FrameKind, failed: &[u32]) -> Option<multirotor_model::FeedbackLaw> {
    let frame = Frame::thesis(kind);
    let faults = FaultSet::new(kind, failed).unwrap();
    let a = Allocator::new(frame.clone(), faults)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    multirotor_model::scenario::stabilizer_for(
        &Dynamics::new(frame, faults).unwrap(),
        &a,
        &StabilizerConfig::default(),
    )
    .ok()
}

#[test]
fn tilt_out_of_reach_at_the_operating_point_is_detected() {
    // hexa {1,2}: hover puts motors 4 and 5 at u_min = 0; Theorem 7 says
    // controllable, but a tilt one way cannot be taken back
    let law = hover_law(FrameKind::Hexa, &[1, 2]).unwrap();
    let out = law.unreachable_tilt_directions();
    assert!(!out.is_empty(), "hexa {{1,2}}");
    // the mirror pair {1,6} as well
    assert!(!hover_law(FrameKind::Hexa, &[1, 6])
        .unwrap()
        .unreachable_tilt_directions()
        .is_empty());
    // intact frames and the hexa with one motor failed reach every tilt
    for (kind, failed) in [
        (FrameKind::Quad, &[][..]),
        (FrameKind::Hexa, &[]),
        (FrameKind::Octo, &[]),
        (FrameKind::Hexa, &[1]),
        (FrameKind::Hexa, &[1, 3]),
        (FrameKind::Octo, &[1]),
    ] {
        let law = hover_law(kind, failed).unwrap();
        assert_eq!(
            law.unreachable_tilt_directions(),
            Vec::<multirotor_model::TiltDirection>::new(),
            "{kind:?} {failed:?}"
        );
    }
    // over every fault set the thesis allows: the flagged ones include the
    // type II quad {2} (it spins: ψ̈ ≠ 0 at the operating point) and the
    // type I hexa {1,2} (it does not); none of them feeds yaw back
    let mut flagged = Vec::new();
    for kind in [FrameKind::Quad, FrameKind::Hexa, FrameKind::Octo] {
        for f in FaultSet::all_in_thesis(kind) {
            let failed: Vec<u32> = f.failed_motors().iter().map(|&m| u32::from(m)).collect();
            if let Some(law) = hover_law(kind, &failed) {
                if !law.unreachable_tilt_directions().is_empty() {
                    assert!(!law.yaw_controlled(), "{kind:?} {}", f.label());
                    flagged.push((kind, f.label(), law.yaw_acceleration_at_operating_point()));
                }
            }
        }
    }
    let spin = |kind, label: &str| {
        flagged
            .iter()
            .find(|(k, l, _)| *k == kind && l == label)
            .map(|(_, _, s)| *s)
    };
    assert!(
        spin(FrameKind::Quad, "{2}").is_some_and(|s| s.abs() > 1.0),
        "{flagged:?}"
    );
    assert!(
        spin(FrameKind::Hexa, "{1,2}").is_some_and(|s| s.abs() < 1e-6),
        "{flagged:?}"
    );
    assert!(spin(FrameKind::Hexa, "{1}").is_none());
}

/// Found by the fuzzer (`plant_node simulate --step 5e-324`): a step so
/// small that duration/step is not a usable count of steps is refused at
/// once instead of running for ever.
#[test]
fn a_step_too_small_to_count_is_refused() {
    for (duration, step) in [(1.0, 5e-324), (1.0, 1e-300), (1e6, 1e-6)] {
        let mut sc = Scenario::new(
            Frame::thesis(FrameKind::Hexa),
            FaultSet::none(FrameKind::Hexa),
        );
        sc.duration = duration;
        sc.step = step;
        let e = run(&sc, |_| {}).unwrap_err().to_string();
        assert!(e.contains("step"), "{e}");
    }
    // a fine step over a short time still runs
    let mut sc = Scenario::new(
        Frame::thesis(FrameKind::Hexa),
        FaultSet::none(FrameKind::Hexa),
    );
    sc.duration = 1e-4;
    sc.step = 1e-6;
    assert_eq!(run(&sc, |_| {}).unwrap().steps, 100);
}
